// libpng / libjpeg wrappers. Both libraries report errors by longjmp; no object with a
// destructor lives between a setjmp and the calls that may jump back to it. Decoding works on
// bytes in memory (the file readers load the file first), with the size limits of image_io.h
// checked before any pixel buffer is allocated.
#include "host/io/image_io.h"

#include <sys/stat.h>

#include <csetjmp>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include <jerror.h>  // JWRN_JPEG_EOF
#include <jpeglib.h>
#include <png.h>

#include "host/io/durable_file.h"

namespace deeptam {
namespace synthetic {

namespace {

constexpr const char* kTooLarge =
    "image dimensions exceed the decoder limit (16384 pixels per side, 64 Mpx)";

Status reject(const char** why, const char* reason) {
  if (why != nullptr) *why = reason;
  return Status::kInvalidArgument;
}

bool within_limits(uint64_t w, uint64_t h, int64_t max_pixels) {
  return w >= 1 && h >= 1 && w <= static_cast<uint64_t>(kMaxImageSide) &&
         h <= static_cast<uint64_t>(kMaxImageSide) && max_pixels > 0 &&
         w * h <= static_cast<uint64_t>(max_pixels);
}

// The whole file in a heap buffer (setup time). Returns false with a reason; only regular files
// of at most kMaxFileBytes are read (a directory or device would report a bogus size).
constexpr long kMaxFileBytes = long{1} << 30;

bool load_file(const char* path, HeapArray<uint8_t>* bytes, const char** why) {
  FILE* f = std::fopen(path, "rb");
  if (!f) {
    if (why != nullptr) *why = "cannot open the file";
    return false;
  }
  struct stat st;
  bool ok = fstat(fileno(f), &st) == 0 && S_ISREG(st.st_mode) && st.st_size <= kMaxFileBytes;
  if (ok) {
    bytes->resize(static_cast<size_t>(st.st_size));
    ok = bytes->size() == 0 || std::fread(bytes->data(), 1, bytes->size(), f) == bytes->size();
  }
  std::fclose(f);
  if (!ok && why != nullptr) *why = "cannot read the file (not a regular file, or unreadable)";
  return ok;
}

struct JpegError {
  jpeg_error_mgr mgr;
  jmp_buf jump;
  bool truncated;
};

void jpeg_error_exit(j_common_ptr cinfo) {
  JpegError* e = reinterpret_cast<JpegError*>(cinfo->err);
  longjmp(e->jump, 1);
}

// Warnings are silent, except that a premature end of data (libjpeg then pads the image with
// grey) makes the decode fail: a truncated file is not a valid frame.
void jpeg_emit(j_common_ptr cinfo, int msg_level) {
  JpegError* e = reinterpret_cast<JpegError*>(cinfo->err);
  if (msg_level < 0 && e->mgr.msg_code == JWRN_JPEG_EOF) e->truncated = true;
}

Status decode_jpeg(const uint8_t* data, size_t size, HeapArray<uint8_t>* rgb, int* width,
                   int* height, const char** why, int64_t max_pixels) {
  jpeg_decompress_struct cinfo;
  JpegError err;
  cinfo.err = jpeg_std_error(&err.mgr);
  err.mgr.error_exit = jpeg_error_exit;
  err.mgr.emit_message = jpeg_emit;
  err.truncated = false;
  if (setjmp(err.jump)) {
    jpeg_destroy_decompress(&cinfo);
    return reject(why, "corrupt JPEG");
  }
  jpeg_create_decompress(&cinfo);
  jpeg_mem_src(&cinfo, data, static_cast<unsigned long>(size));
  jpeg_read_header(&cinfo, TRUE);
  if (!within_limits(cinfo.image_width, cinfo.image_height, max_pixels)) {
    jpeg_destroy_decompress(&cinfo);
    return reject(why, kTooLarge);
  }
  cinfo.out_color_space = JCS_RGB;
  jpeg_start_decompress(&cinfo);
  const int w = static_cast<int>(cinfo.output_width), h = static_cast<int>(cinfo.output_height);
  if (!within_limits(cinfo.output_width, cinfo.output_height, max_pixels) ||
      cinfo.output_components != 3) {
    jpeg_destroy_decompress(&cinfo);
    return reject(why, "corrupt JPEG");
  }
  rgb->resize(static_cast<size_t>(w) * static_cast<size_t>(h) * 3);
  while (cinfo.output_scanline < cinfo.output_height && !err.truncated) {
    JSAMPROW row =
        rgb->data() + static_cast<size_t>(cinfo.output_scanline) * static_cast<size_t>(w) * 3;
    jpeg_read_scanlines(&cinfo, &row, 1);
  }
  if (!err.truncated) jpeg_finish_decompress(&cinfo);
  jpeg_destroy_decompress(&cinfo);
  if (err.truncated) return reject(why, "truncated JPEG (premature end of data)");
  *width = w;
  *height = h;
  return Status::kOk;
}

Status decode_png_rgb8(const uint8_t* data, size_t size, HeapArray<uint8_t>* rgb, int* width,
                       int* height, const char** why, int64_t max_pixels) {
  png_image img;
  std::memset(&img, 0, sizeof img);
  img.version = PNG_IMAGE_VERSION;
  if (!png_image_begin_read_from_memory(&img, data, size)) {
    return reject(why, "corrupt or truncated PNG");
  }
  if (!within_limits(img.width, img.height, max_pixels)) {
    png_image_free(&img);
    return reject(why, kTooLarge);
  }
  img.format = PNG_FORMAT_RGB;
  rgb->resize(PNG_IMAGE_SIZE(img));
  if (!png_image_finish_read(&img, nullptr, rgb->data(), 0, nullptr)) {
    png_image_free(&img);
    return reject(why, "corrupt or truncated PNG");
  }
  *width = static_cast<int>(img.width);
  *height = static_cast<int>(img.height);
  return Status::kOk;
}

struct MemoryReader {
  const uint8_t* data;
  size_t size, pos;
};

void png_read_memory(png_structp png, png_bytep out, png_size_t n) {
  MemoryReader* r = static_cast<MemoryReader*>(png_get_io_ptr(png));
  if (n > r->size - r->pos) png_error(png, "truncated");
  std::memcpy(out, r->data + r->pos, n);
  r->pos += n;
}

void png_silent_warning(png_structp, png_const_charp) {}

// libpng's default error handler prints "libpng error: ..." to stderr before it jumps; the
// callers report every failure themselves, naming the file.
[[noreturn]] void png_silent_error(png_structp png, png_const_charp) { png_longjmp(png, 1); }

}  // namespace

Status decode_image_rgb8(const uint8_t* data, size_t size, HeapArray<uint8_t>* rgb, int* width,
                         int* height, const char** why, int64_t max_pixels) {
  if (data != nullptr && size >= 3 && data[0] == 0xFF && data[1] == 0xD8 && data[2] == 0xFF) {
    return decode_jpeg(data, size, rgb, width, height, why, max_pixels);
  }
  if (data != nullptr && size >= 8 && png_sig_cmp(data, 0, 8) == 0) {
    return decode_png_rgb8(data, size, rgb, width, height, why, max_pixels);
  }
  return reject(why, "not a PNG or JPEG file (unknown signature)");
}

Status read_image_rgb8(const char* path, HeapArray<uint8_t>* rgb, int* width, int* height,
                       const char** why) {
  HeapArray<uint8_t> bytes;
  if (!load_file(path, &bytes, why)) return Status::kInvalidArgument;
  return decode_image_rgb8(bytes.data(), bytes.size(), rgb, width, height, why);
}

Status decode_png_gray16(const uint8_t* data, size_t size, HeapArray<uint16_t>* out, int* width,
                         int* height, const char** why, int64_t max_pixels) {
  if (data == nullptr || size < 8 || png_sig_cmp(data, 0, 8) != 0) {
    return reject(why, "not a PNG file (bad signature)");
  }
  MemoryReader reader{data, size, 0};
  png_structp png =
      png_create_read_struct(PNG_LIBPNG_VER_STRING, nullptr, png_silent_error, png_silent_warning);
  png_infop info = png ? png_create_info_struct(png) : nullptr;
  if (!png || !info) {
    png_destroy_read_struct(&png, &info, nullptr);
    return reject(why, "out of memory");
  }
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_read_struct(&png, &info, nullptr);
    return reject(why, "corrupt or truncated PNG");
  }
  png_set_read_fn(png, &reader, png_read_memory);
  png_set_user_limits(png, kMaxImageSide, kMaxImageSide);
  png_read_info(png, info);
  const png_uint_32 uw = png_get_image_width(png, info), uh = png_get_image_height(png, info);
  if (png_get_color_type(png, info) != PNG_COLOR_TYPE_GRAY || png_get_bit_depth(png, info) != 16) {
    png_destroy_read_struct(&png, &info, nullptr);
    return reject(why, "not a 16-bit greyscale PNG");
  }
  if (!within_limits(uw, uh, max_pixels)) {
    png_destroy_read_struct(&png, &info, nullptr);
    return reject(why, kTooLarge);
  }
  const int w = static_cast<int>(uw), h = static_cast<int>(uh);
  png_set_swap(png);
  const int passes = png_set_interlace_handling(png);
  png_read_update_info(png, info);
  if (png_get_rowbytes(png, info) != static_cast<size_t>(w) * 2) {
    png_destroy_read_struct(&png, &info, nullptr);
    return reject(why, "not a 16-bit greyscale PNG");
  }
  out->resize(static_cast<size_t>(w) * static_cast<size_t>(h));
  for (int pass = 0; pass < passes; ++pass) {
    for (int y = 0; y < h; ++y) {
      png_read_row(png,
                   reinterpret_cast<png_bytep>(out->data() +
                                               static_cast<size_t>(y) * static_cast<size_t>(w)),
                   nullptr);
    }
  }
  png_read_end(png, nullptr);
  png_destroy_read_struct(&png, &info, nullptr);
  *width = w;
  *height = h;
  return Status::kOk;
}

Status read_png_gray16(const char* path, HeapArray<uint16_t>* data, int* width, int* height,
                       const char** why) {
  HeapArray<uint8_t> bytes;
  if (!load_file(path, &bytes, why)) return Status::kInvalidArgument;
  return decode_png_gray16(bytes.data(), bytes.size(), data, width, height, why);
}

namespace {

void png_write_memory(png_structp png, png_bytep data, png_size_t n) {
  auto* out = static_cast<std::vector<uint8_t>*>(png_get_io_ptr(png));
  out->insert(out->end(), data, data + n);
}

void png_flush_memory(png_structp) {}

Status encode_png(const void* data, int width, int height, int bit_depth, int color_type,
                  int channels, int level, std::vector<uint8_t>* out) {
  out->clear();
  png_structp png =
      png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, png_silent_error, png_silent_warning);
  png_infop info = png ? png_create_info_struct(png) : nullptr;
  if (!png || !info) {
    png_destroy_write_struct(&png, &info);
    return Status::kInternal;  // libpng could not allocate its state
  }
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    return Status::kInvalidArgument;
  }
  png_set_write_fn(png, out, png_write_memory, png_flush_memory);
  png_set_compression_level(png, level);
  png_set_IHDR(png, info, static_cast<png_uint_32>(width), static_cast<png_uint_32>(height),
               bit_depth, color_type, PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT,
               PNG_FILTER_TYPE_DEFAULT);
  png_write_info(png, info);
  if (bit_depth == 16) png_set_swap(png);  // PNG stores 16-bit samples big-endian
  const size_t stride = static_cast<size_t>(width) * static_cast<size_t>(channels) *
                        static_cast<size_t>(bit_depth / 8);
  const png_byte* bytes = static_cast<const png_byte*>(data);
  for (int y = 0; y < height; ++y) {
    png_write_row(png, bytes + static_cast<size_t>(y) * stride);
  }
  png_write_end(png, nullptr);
  png_destroy_write_struct(&png, &info);
  return Status::kOk;
}

Status write_png(const char* path, const void* data, int width, int height, int bit_depth,
                 int color_type, int channels, int level, std::string* error) {
  std::vector<uint8_t> bytes;
  std::string why;
  const Status s = encode_png(data, width, height, bit_depth, color_type, channels, level, &bytes);
  if (s != Status::kOk) {
    why = std::string(path) + ": cannot encode PNG";
  } else if (io::write_file_atomic(path, bytes.data(), bytes.size(), &why) == Status::kOk) {
    return Status::kOk;
  }
  if (error != nullptr) *error = why;
  return Status::kDeviceError;
}

}  // namespace

Status write_png_rgb8(const char* path, const uint8_t* rgb, int width, int height, int level,
                      std::string* error) {
  return write_png(path, rgb, width, height, 8, PNG_COLOR_TYPE_RGB, 3, level, error);
}

Status write_png_gray16(const char* path, const uint16_t* data, int width, int height, int level,
                        std::string* error) {
  return write_png(path, data, width, height, 16, PNG_COLOR_TYPE_GRAY, 1, level, error);
}

}  // namespace synthetic
}  // namespace deeptam
