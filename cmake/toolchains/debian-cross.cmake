# The part of the Debian cross toolchain files that they share; the including file sets
# DEEPTAM_TRIPLET (aarch64-linux-gnu, arm-linux-gnueabihf) and its -march flags first.
#
# The target's libraries (libpng, libjpeg, zlib, snappy, libcamera) come from either
#  - Debian's multiarch packages (libpng-dev:arm64 ..., scripts/install-deps.sh adds them):
#    libraries in /usr/lib/<triplet>, headers in /usr/include and /usr/include/<triplet>; the C
#    library is the cross compiler's own (/usr/<triplet>); or
#  - a sysroot given by the environment variable DEEPTAM_SYSROOT (Debian's target packages, libc6-dev
#    included, unpacked with dpkg-deb -x, or a copy of a board's root file system).
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_C_COMPILER ${DEEPTAM_TRIPLET}-gcc)
set(CMAKE_CXX_COMPILER ${DEEPTAM_TRIPLET}-g++)
set(CMAKE_LIBRARY_ARCHITECTURE ${DEEPTAM_TRIPLET})
if(DEFINED ENV{DEEPTAM_SYSROOT} AND NOT "$ENV{DEEPTAM_SYSROOT}" STREQUAL "")
  set(_deeptam_root $ENV{DEEPTAM_SYSROOT})
  set(CMAKE_SYSROOT ${_deeptam_root})
  set(CMAKE_FIND_ROOT_PATH ${_deeptam_root})
  set(_deeptam_qemu_root ${_deeptam_root})
else()
  set(_deeptam_root "")
  set(CMAKE_FIND_ROOT_PATH /usr/${DEEPTAM_TRIPLET} /)
  # qemu-user's library root: the multiarch C library when it is installed, else the cross
  # compiler's (scripts/lib/qemu_root.sh says why: qemu 7.2 hangs in a guest's fork and
  # pthread_create with the cross compiler's C library once the multiarch one is installed).
  if(EXISTS /usr/lib/${DEEPTAM_TRIPLET}/libc.so.6)
    set(_deeptam_qemu_root /)
  else()
    set(_deeptam_qemu_root /usr/${DEEPTAM_TRIPLET})
  endif()
endif()
# Arch-specific headers of the multiarch packages (jconfig.h, zconf.h ...): searched after the
# compiler's own include folders, so the cross compiler's C library headers keep precedence.
string(APPEND CMAKE_C_FLAGS_INIT " -idirafter ${_deeptam_root}/usr/include/${DEEPTAM_TRIPLET}")
string(APPEND CMAKE_CXX_FLAGS_INIT " -idirafter ${_deeptam_root}/usr/include/${DEEPTAM_TRIPLET}")
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE BOTH)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE BOTH)
# pkg-config (libcamera) reads the target's .pc files only.
set(ENV{PKG_CONFIG_LIBDIR} "${_deeptam_root}/usr/lib/${DEEPTAM_TRIPLET}/pkgconfig:${_deeptam_root}/usr/share/pkgconfig")
set(ENV{PKG_CONFIG_PATH} "")
set(ENV{PKG_CONFIG_SYSROOT_DIR} "${_deeptam_root}")
