# qemu_root TRIPLET: the library root for `qemu-<arch> -L` (sourced by the test scripts; the same
# rule as cmake/toolchains/debian-cross.cmake). With Debian's multiarch C library installed
# (libc6:arm64 / libc6:armhf, which scripts/install-deps.sh brings with the target's -dev
# packages) it is "/": qemu-user 7.2 hangs in fork and pthread_create (armhf: crashes) of a guest
# that takes its C library from the cross compiler's /usr/TRIPLET while the multiarch one is
# installed (measured on Debian bookworm, qemu 1:7.2+dfsg-7+deb12u18). Without it: /usr/TRIPLET.
qemu_root() {
  if [[ -e /usr/lib/$1/libc.so.6 ]]; then echo /; else echo "/usr/$1"; fi
}
