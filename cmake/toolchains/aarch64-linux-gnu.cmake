# Debian's aarch64 cross compiler (g++-aarch64-linux-gnu). Baseline flags only (armv8-a);
# the NEON dot-product kernels get their flags per object library. Tests run under qemu-aarch64.
set(CMAKE_SYSTEM_PROCESSOR aarch64)
set(DEEPTAM_TRIPLET aarch64-linux-gnu)
set(CMAKE_C_FLAGS_INIT "-march=armv8-a")
set(CMAKE_CXX_FLAGS_INIT "-march=armv8-a")
include(${CMAKE_CURRENT_LIST_DIR}/debian-cross.cmake)
# DEEPTAM_QEMU_CPU picks the emulated core: cortex-a53 (plain NEON) or max (dot product).
if(NOT DEFINED DEEPTAM_QEMU_CPU)
  set(DEEPTAM_QEMU_CPU max)
endif()
set(CMAKE_CROSSCOMPILING_EMULATOR qemu-aarch64;-L;${_deeptam_qemu_root};-cpu;${DEEPTAM_QEMU_CPU})
