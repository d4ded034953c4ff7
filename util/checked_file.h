#pragma once
// Checks on files before a long computation reads or writes them, beside
// util/atomic_file.h.
//
// ReadFile (atomic_file.h) reads only regular files, of at most
// kMaxReadFileBytes: a FIFO, a device or a directory is refused without
// reading from it (the open does not block), so a wrong path can neither
// hang nor read forever. The overload here takes another limit.

#include <cstdint>
#include <filesystem>
#include <string>

#include "util/expected.h"

namespace rigcal {

// Far beyond any field, epoch.json, config or result file; small enough
// that a wrong path cannot exhaust memory.
inline constexpr uint64_t kMaxReadFileBytes = 256ull << 20;

// ReadFile with a limit of `max_bytes`; the error names the path and says
// what is wrong (the errno text, "not a regular file", or the size).
Expected<std::string> ReadFile(const std::filesystem::path& path, uint64_t max_bytes);

// Checks that `path` can be written with WriteFileAtomically: its folder
// exists and takes a new file (a temporary is created and removed). The
// error names `path` and the folder.
Status CheckWritable(const std::filesystem::path& path);

// Removes the temporaries ".<name>.tmp.*" that an interrupted
// WriteFileAtomically(path) (a kill, a power cut) left beside `path`;
// returns how many. For files one writer owns, such as a result file.
int RemoveStaleTemporariesOf(const std::filesystem::path& path);

}  // namespace rigcal
