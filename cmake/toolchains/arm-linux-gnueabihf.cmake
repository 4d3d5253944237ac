# Debian's armhf cross compiler (g++-arm-linux-gnueabihf). Baseline armv7-a + VFPv3-D16, hard
# float; NEON is detected at run time and its kernels get -mfpu=neon per object library.
set(CMAKE_SYSTEM_PROCESSOR armv7l)
set(DEEPTAM_TRIPLET arm-linux-gnueabihf)
# 64-bit file offsets and inode numbers: without them readdir() fails with EOVERFLOW on large
# file systems (and under qemu-arm on a 64-bit host).
set(CMAKE_C_FLAGS_INIT "-march=armv7-a -mfpu=vfpv3-d16 -mfloat-abi=hard -D_FILE_OFFSET_BITS=64")
set(CMAKE_CXX_FLAGS_INIT "-march=armv7-a -mfpu=vfpv3-d16 -mfloat-abi=hard -D_FILE_OFFSET_BITS=64")
include(${CMAKE_CURRENT_LIST_DIR}/debian-cross.cmake)
if(NOT DEFINED DEEPTAM_QEMU_CPU)
  set(DEEPTAM_QEMU_CPU cortex-a15)
endif()
set(CMAKE_CROSSCOMPILING_EMULATOR qemu-arm;-L;${_deeptam_qemu_root};-cpu;${DEEPTAM_QEMU_CPU})
