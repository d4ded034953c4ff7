// SPDX-License-Identifier: Apache-2.0
#pragma once
// Replacing a published directory whole (atomic_file.h publishes new ones).

#include <filesystem>
#include <string>
#include <vector>

#include "util/atomic_file.h"

namespace rigcal {

// Like WriteDirectoryAtomically, but an existing directory `parent/name` is
// replaced: the new one is written beside it and the two are swapped in one
// rename (RENAME_EXCHANGE), so a reader sees the old directory or the whole
// new one; the old one is then removed. The caller decides whether the
// existing directory may go. A missing one is simply created.
Status ReplaceDirectoryAtomically(const std::filesystem::path& parent, const std::string& name,
                                  const std::vector<NamedBytes>& files);

}  // namespace rigcal
