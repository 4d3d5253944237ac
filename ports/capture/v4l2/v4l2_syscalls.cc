#include "ports/capture/v4l2/v4l2_syscalls.h"

#include <fcntl.h>
#include <sys/ioctl.h>
#include <sys/mman.h>
#include <unistd.h>

namespace deeptam {
namespace capture {
namespace v4l2 {
namespace {

int sys_open(void*, const char* path, int flags) { return ::open(path, flags); }
int sys_close(void*, int fd) { return ::close(fd); }
int sys_ioctl(void*, int fd, unsigned long request, void* arg) { return ::ioctl(fd, request, arg); }
void* sys_mmap(void*, void* addr, size_t length, int prot, int flags, int fd, off_t offset) {
  return ::mmap(addr, length, prot, flags, fd, offset);
}
int sys_munmap(void*, void* addr, size_t length) { return ::munmap(addr, length); }
int sys_poll(void*, struct pollfd* fds, nfds_t nfds, int timeout_ms) {
  return ::poll(fds, nfds, timeout_ms);
}

constexpr Syscalls kSystem = {sys_open,   sys_close, sys_ioctl, sys_mmap,
                              sys_munmap, sys_poll,  nullptr};

}  // namespace

const Syscalls& system_syscalls() { return kSystem; }

}  // namespace v4l2
}  // namespace capture
}  // namespace deeptam
