#pragma once
// Crash-safe file and directory publication: content is written under a
// temporary name in the destination's directory, fsynced, renamed over the
// final name and the directory fsynced, so a reader (or a reboot after a power
// cut) sees either the old state or the whole new file, never a part.

#include <filesystem>
#include <span>
#include <string_view>

#include "util/expected.h"

namespace rigcal {

// Writes `bytes` to `path` atomically, replacing any existing file.
Status WriteFileAtomically(const std::filesystem::path& path, std::span<const std::byte> bytes);
Status WriteFileAtomically(const std::filesystem::path& path, std::string_view text);

// Flushes `path` (a file or a directory) to stable storage.
Status FsyncPath(const std::filesystem::path& path);

// Reads a whole file; the error names the path and the errno text.
Expected<std::string> ReadFile(const std::filesystem::path& path);

}  // namespace rigcal
