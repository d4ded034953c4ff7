// SPDX-License-Identifier: Apache-2.0
#pragma once
// Crash-safe file and directory publication: content is written under a
// temporary name in the destination's directory, fsynced, renamed over the
// final name and the directory fsynced, so a reader (or a reboot after a power
// cut) sees either the old state or the whole new file, never a part.

#include <filesystem>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "util/expected.h"

namespace rigcal {

// Writes `bytes` to `path` atomically, replacing any existing file.
Status WriteFileAtomically(const std::filesystem::path& path, std::span<const std::byte> bytes);
Status WriteFileAtomically(const std::filesystem::path& path, std::string_view text);

// One file of a directory published by WriteDirectoryAtomically.
struct NamedBytes {
  std::string name;  // a plain file name, no '/'
  std::span<const std::byte> bytes;
};

// Creates directory `parent/name` holding exactly `files`, atomically: the
// files are written and fsynced in a hidden temporary directory beside it
// (".<name>.tmp.<random>"), which is then renamed to `name` and `parent`
// fsynced. An existing `parent/name` is never replaced: that is an error.
// On any failure the temporary is removed and nothing is visible.
Status WriteDirectoryAtomically(const std::filesystem::path& parent, const std::string& name,
                                const std::vector<NamedBytes>& files);

// Removes the temporaries that an interrupted WriteFileAtomically or
// WriteDirectoryAtomically left in `dir` (names starting with '.' and
// holding ".tmp."); returns how many were removed.
int RemoveStaleTemporaries(const std::filesystem::path& dir);

// True for a name that WriteFileAtomically/WriteDirectoryAtomically uses for
// its temporaries; readers skip such entries.
bool IsAtomicTemporaryName(const std::string& name);

// Flushes `path` (a file or a directory) to stable storage.
Status FsyncPath(const std::filesystem::path& path);

// Reads a whole regular file, of at most kMaxReadFileBytes
// (util/checked_file.h); the error names the path and what is wrong.
Expected<std::string> ReadFile(const std::filesystem::path& path);

}  // namespace rigcal
