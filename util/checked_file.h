// SPDX-License-Identifier: Apache-2.0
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
#include <initializer_list>
#include <string>
#include <string_view>
#include <utility>

#include "util/expected.h"

namespace rigcal {

// Far beyond any field, epoch.json, config or result file; small enough
// that a wrong path cannot exhaust memory.
inline constexpr uint64_t kMaxReadFileBytes = 256ull << 20;

// ReadFile with a limit of `max_bytes`; the error names the path and says
// what is wrong (the errno text, "not a regular file", or the size).
Expected<std::string> ReadFile(const std::filesystem::path& path, uint64_t max_bytes);

// Checks that `path` can be written with WriteFileAtomically: its folder
// exists and takes a new file (a temporary is created and removed), and
// what is at `path`, if anything, is a regular file (CheckReplaceable). The
// error names `path` and the folder.
Status CheckWritable(const std::filesystem::path& path);

// Whether WriteFileAtomically may replace what is at `path`: nothing, or a
// regular file (through a symbolic link, the file it names). A directory, a
// FIFO, a socket or a device is refused: renaming over it would put a file
// in its place (as root, over /dev/full). The error says what is there.
Status CheckReplaceable(const std::filesystem::path& path);

// An output path that is also one of the command's inputs (`inputs`: what
// each is, e.g. "--field", and its path; empty paths skipped) is refused:
// writing the output would destroy the input. Two paths are the same when
// they name the same file (std::filesystem::equivalent, so links and "./"
// count), or, for a file not there yet, the same canonical path. The error
// reads "<what> <out> is the <input what> file; give another path".
Status RefuseOutputOverInput(
    std::string_view what, const std::filesystem::path& out,
    std::initializer_list<std::pair<std::string_view, std::filesystem::path>> inputs);

// An existing non-empty file at `out` that does not hold `mark` (what every
// file of the kind the command writes holds, e.g. "rigcal.calibration/1")
// is not the command's to replace: refused, "<out>: exists and is not
// <kind>; nothing is written over it (remove it, or give another path)".
// Nothing there, an empty file, or one of the kind pass.
Status RefuseToReplaceForeign(const std::filesystem::path& out, std::string_view mark,
                              std::string_view kind);

// Removes the temporaries ".<name>.tmp.*" that an interrupted
// WriteFileAtomically(path) (a kill, a power cut) left beside `path`;
// returns how many. For files one writer owns, such as a result file.
int RemoveStaleTemporariesOf(const std::filesystem::path& path);

}  // namespace rigcal
