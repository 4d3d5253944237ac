// PNG/JPEG reading and PNG writing for the renderer and its tools (libpng, libjpeg-turbo).
#ifndef DEEPTAM_PORTS_CAPTURE_SYNTHETIC_IMAGE_IO_H_
#define DEEPTAM_PORTS_CAPTURE_SYNTHETIC_IMAGE_IO_H_

#include <cstdint>

#include "deeptam/status.h"
#include "ports/capture/synthetic/heap_array.h"

namespace deeptam {
namespace synthetic {

/// Decodes a PNG (any colour type and bit depth) or JPEG file to 8-bit RGB. The format is chosen
/// from the file's signature. Allocates *rgb (setup time). Returns kInvalidArgument when the file
/// cannot be opened or decoded.
Status read_image_rgb8(const char* path, HeapArray<uint8_t>* rgb, int* width, int* height);

/// Writes w x h interleaved RGB8 as PNG. `level` is the zlib level (0-9). Returns kDeviceError
/// when the file cannot be written.
Status write_png_rgb8(const char* path, const uint8_t* rgb, int width, int height, int level);

/// Writes w x h 16-bit greyscale (native-endian values, stored big-endian as PNG requires).
Status write_png_gray16(const char* path, const uint16_t* data, int width, int height, int level);

/// Reads a 16-bit greyscale PNG (as written by write_png_gray16). Allocates *data.
Status read_png_gray16(const char* path, HeapArray<uint16_t>* data, int* width, int* height);

}  // namespace synthetic
}  // namespace deeptam

#endif  // DEEPTAM_PORTS_CAPTURE_SYNTHETIC_IMAGE_IO_H_
