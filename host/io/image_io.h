// PNG/JPEG reading and PNG writing for the renderer and its tools (libpng, libjpeg-turbo).
#ifndef DEEPTAM_HOST_IO_IMAGE_IO_H_
#define DEEPTAM_HOST_IO_IMAGE_IO_H_

#include <cstddef>
#include <cstdint>
#include <string>

#include "deeptam/status.h"
#include "host/synthetic/heap_array.h"

namespace deeptam {
namespace synthetic {

/// Decoder limits: a hostile header cannot make a decoder allocate more than this. Larger
/// images are rejected (kInvalidArgument, reason "image dimensions exceed the decoder limit").
constexpr int kMaxImageSide = 16384;
constexpr int64_t kMaxImagePixels = int64_t{1} << 26;  // 64 Mpx: 192 MiB of RGB8

/// Decodes a PNG (any colour type and bit depth) or JPEG file to 8-bit RGB. The format is chosen
/// from the file's signature. Allocates *rgb (setup time). Returns kInvalidArgument when the file
/// cannot be opened or decoded (a truncated JPEG included); *why (optional) then points to a
/// static reason.
Status read_image_rgb8(const char* path, HeapArray<uint8_t>* rgb, int* width, int* height,
                       const char** why = nullptr);

/// As read_image_rgb8(), from `size` bytes in memory. Images with more than `max_pixels` pixels
/// or a side above kMaxImageSide are rejected before any pixel buffer is allocated.
Status decode_image_rgb8(const uint8_t* data, size_t size, HeapArray<uint8_t>* rgb, int* width,
                         int* height, const char** why = nullptr,
                         int64_t max_pixels = kMaxImagePixels);

/// Writes w x h interleaved RGB8 as PNG. `level` is the zlib level (0-9). The file is encoded in
/// memory and written atomically (io::write_file_atomic: the old file or the whole new one,
/// never a part). Returns kDeviceError when it cannot be written; *error (optional) is then
/// "PATH: reason".
Status write_png_rgb8(const char* path, const uint8_t* rgb, int width, int height, int level,
                      std::string* error = nullptr);

/// Writes w x h 16-bit greyscale (native-endian values, stored big-endian as PNG requires), as
/// write_png_rgb8() does.
Status write_png_gray16(const char* path, const uint16_t* data, int width, int height, int level,
                        std::string* error = nullptr);

/// Reads a 16-bit greyscale PNG (as written by write_png_gray16; other colour types and bit
/// depths are rejected). Allocates *data. kInvalidArgument with a static reason in *why.
Status read_png_gray16(const char* path, HeapArray<uint16_t>* data, int* width, int* height,
                       const char** why = nullptr);

/// As read_png_gray16(), from `size` bytes in memory (limits as decode_image_rgb8()).
Status decode_png_gray16(const uint8_t* data, size_t size, HeapArray<uint16_t>* out, int* width,
                         int* height, const char** why = nullptr,
                         int64_t max_pixels = kMaxImagePixels);

}  // namespace synthetic
}  // namespace deeptam

#endif  // DEEPTAM_HOST_IO_IMAGE_IO_H_
