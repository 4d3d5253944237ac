// The system calls of the V4L2 frame source, behind a table of function pointers, so tests and
// fuzzers drive the source with a simulated driver (host/v4l2_sim/sim_driver.h) and no
// camera. Each entry has the signature and errno contract of the system call it stands for:
// -1 (or MAP_FAILED) with errno set on failure.
#ifndef DEEPTAM_PORTS_CAPTURE_V4L2_V4L2_SYSCALLS_H_
#define DEEPTAM_PORTS_CAPTURE_V4L2_V4L2_SYSCALLS_H_

#include <poll.h>
#include <sys/types.h>

#include <cstddef>

namespace deeptam {
namespace capture {
namespace v4l2 {

/// System-call table. `ctx` is passed back verbatim to every entry (the simulated driver's
/// state; unused by the real table). All entries are required.
struct Syscalls {
  int (*open)(void* ctx, const char* path, int flags);
  int (*close)(void* ctx, int fd);
  /// ioctl(fd, request, arg); EINTR is retried by the caller.
  int (*ioctl)(void* ctx, int fd, unsigned long request, void* arg);
  void* (*mmap)(void* ctx, void* addr, size_t length, int prot, int flags, int fd, off_t offset);
  int (*munmap)(void* ctx, void* addr, size_t length);
  int (*poll)(void* ctx, struct pollfd* fds, nfds_t nfds, int timeout_ms);
  void* ctx;
};

/// The real system calls (open(2), close(2), ioctl(2), mmap(2), munmap(2), poll(2)).
/// A static table; never null.
const Syscalls& system_syscalls();

}  // namespace v4l2
}  // namespace capture
}  // namespace deeptam

#endif  // DEEPTAM_PORTS_CAPTURE_V4L2_V4L2_SYSCALLS_H_
