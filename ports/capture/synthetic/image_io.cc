// libpng / libjpeg wrappers. Both libraries report errors by longjmp; no object with a
// destructor lives between a setjmp and the calls that may jump back to it.
#include "ports/capture/synthetic/image_io.h"

#include <csetjmp>
#include <cstdio>
#include <cstring>

#include <jpeglib.h>
#include <png.h>

namespace deeptam {
namespace synthetic {

namespace {

struct JpegError {
  jpeg_error_mgr mgr;
  jmp_buf jump;
};

void jpeg_error_exit(j_common_ptr cinfo) {
  JpegError* e = reinterpret_cast<JpegError*>(cinfo->err);
  longjmp(e->jump, 1);
}

void jpeg_silent(j_common_ptr, int) {}

Status read_jpeg(FILE* f, HeapArray<uint8_t>* rgb, int* width, int* height) {
  jpeg_decompress_struct cinfo;
  JpegError err;
  cinfo.err = jpeg_std_error(&err.mgr);
  err.mgr.error_exit = jpeg_error_exit;
  err.mgr.emit_message = jpeg_silent;
  if (setjmp(err.jump)) {
    jpeg_destroy_decompress(&cinfo);
    return Status::kInvalidArgument;
  }
  jpeg_create_decompress(&cinfo);
  jpeg_stdio_src(&cinfo, f);
  jpeg_read_header(&cinfo, TRUE);
  cinfo.out_color_space = JCS_RGB;
  jpeg_start_decompress(&cinfo);
  const int w = static_cast<int>(cinfo.output_width), h = static_cast<int>(cinfo.output_height);
  rgb->resize(static_cast<size_t>(w) * static_cast<size_t>(h) * 3);
  while (cinfo.output_scanline < cinfo.output_height) {
    JSAMPROW row = rgb->data() + static_cast<size_t>(cinfo.output_scanline) * static_cast<size_t>(w) * 3;
    jpeg_read_scanlines(&cinfo, &row, 1);
  }
  jpeg_finish_decompress(&cinfo);
  jpeg_destroy_decompress(&cinfo);
  *width = w;
  *height = h;
  return Status::kOk;
}

Status read_png_rgb8(const char* path, HeapArray<uint8_t>* rgb, int* width, int* height) {
  png_image img;
  std::memset(&img, 0, sizeof img);
  img.version = PNG_IMAGE_VERSION;
  if (!png_image_begin_read_from_file(&img, path)) return Status::kInvalidArgument;
  img.format = PNG_FORMAT_RGB;
  rgb->resize(PNG_IMAGE_SIZE(img));
  if (!png_image_finish_read(&img, nullptr, rgb->data(), 0, nullptr)) {
    png_image_free(&img);
    return Status::kInvalidArgument;
  }
  *width = static_cast<int>(img.width);
  *height = static_cast<int>(img.height);
  return Status::kOk;
}

Status write_png(const char* path, const void* data, int width, int height, int bit_depth,
                 int color_type, int channels, int level) {
  FILE* f = std::fopen(path, "wb");
  if (!f) return Status::kDeviceError;
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  png_infop info = png ? png_create_info_struct(png) : nullptr;
  if (!png || !info) {
    png_destroy_write_struct(&png, &info);
    std::fclose(f);
    return Status::kDeviceError;
  }
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    std::fclose(f);
    return Status::kDeviceError;
  }
  png_init_io(png, f);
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
  return std::fclose(f) == 0 ? Status::kOk : Status::kDeviceError;
}

}  // namespace

Status read_image_rgb8(const char* path, HeapArray<uint8_t>* rgb, int* width, int* height) {
  FILE* f = std::fopen(path, "rb");
  if (!f) return Status::kInvalidArgument;
  unsigned char sig[8] = {0};
  const size_t n = std::fread(sig, 1, sizeof sig, f);
  if (n >= 3 && sig[0] == 0xFF && sig[1] == 0xD8 && sig[2] == 0xFF) {
    std::rewind(f);
    const Status s = read_jpeg(f, rgb, width, height);
    std::fclose(f);
    return s;
  }
  std::fclose(f);
  if (n == 8 && png_sig_cmp(sig, 0, 8) == 0) return read_png_rgb8(path, rgb, width, height);
  return Status::kInvalidArgument;
}

Status write_png_rgb8(const char* path, const uint8_t* rgb, int width, int height, int level) {
  return write_png(path, rgb, width, height, 8, PNG_COLOR_TYPE_RGB, 3, level);
}

Status write_png_gray16(const char* path, const uint16_t* data, int width, int height, int level) {
  return write_png(path, data, width, height, 16, PNG_COLOR_TYPE_GRAY, 1, level);
}

Status read_png_gray16(const char* path, HeapArray<uint16_t>* data, int* width, int* height) {
  png_image img;
  std::memset(&img, 0, sizeof img);
  img.version = PNG_IMAGE_VERSION;
  if (!png_image_begin_read_from_file(&img, path)) return Status::kInvalidArgument;
  if ((img.format & PNG_FORMAT_FLAG_LINEAR) == 0 || (img.format & PNG_FORMAT_FLAG_COLOR) != 0) {
    png_image_free(&img);
    return Status::kInvalidArgument;
  }
  // The simplified API would apply gamma to 16-bit data; read the raw rows instead.
  png_image_free(&img);
  FILE* f = std::fopen(path, "rb");
  if (!f) return Status::kInvalidArgument;
  png_structp png = png_create_read_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  png_infop info = png ? png_create_info_struct(png) : nullptr;
  if (!png || !info) {
    png_destroy_read_struct(&png, &info, nullptr);
    std::fclose(f);
    return Status::kInvalidArgument;
  }
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_read_struct(&png, &info, nullptr);
    std::fclose(f);
    return Status::kInvalidArgument;
  }
  png_init_io(png, f);
  png_read_info(png, info);
  const int w = static_cast<int>(png_get_image_width(png, info));
  const int h = static_cast<int>(png_get_image_height(png, info));
  png_set_swap(png);
  png_read_update_info(png, info);
  data->resize(static_cast<size_t>(w) * static_cast<size_t>(h));
  for (int y = 0; y < h; ++y) {
    png_read_row(png, reinterpret_cast<png_bytep>(data->data() + static_cast<size_t>(y) * static_cast<size_t>(w)), nullptr);
  }
  png_read_end(png, nullptr);
  png_destroy_read_struct(&png, &info, nullptr);
  std::fclose(f);
  *width = w;
  *height = h;
  return Status::kOk;
}

}  // namespace synthetic
}  // namespace deeptam
