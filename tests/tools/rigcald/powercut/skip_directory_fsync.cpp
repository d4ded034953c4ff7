// SPDX-License-Identifier: Apache-2.0
// A test-only switch for the power-cut test, never linked into rigcal: loaded
// with LD_PRELOAD, it makes fsync() of a directory return at once without
// flushing anything. rigcald then still writes every epoch under a temporary
// name, fsyncs its files and renames it into place, but the rename is no
// longer forced to disk: after a power cut an epoch that rigcald reported as
// stored can be missing. powercut_test.sh --skip-directory-fsync shows that the
// test finds such epochs.

#include <dlfcn.h>
#include <sys/stat.h>
#include <unistd.h>

extern "C" int fsync(int fd) {
  struct stat st {};
  if (::fstat(fd, &st) == 0 && S_ISDIR(st.st_mode)) return 0;
  using Fsync = int (*)(int);
  static const auto real = reinterpret_cast<Fsync>(::dlsym(RTLD_NEXT, "fsync"));
  return real ? real(fd) : -1;
}
