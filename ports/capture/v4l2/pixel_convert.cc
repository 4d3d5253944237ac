#include "ports/capture/v4l2/pixel_convert.h"

#include <cstring>

#if DEEPTAM_HAVE_JPEG
#include <csetjmp>
#include <cstdio>

#include <jpeglib.h>
#endif

namespace deeptam {
namespace capture {
namespace {

// Q16 coefficients of one matrix: R = cy*(Y-y0) + crv*(V-128), G = cy*(Y-y0) - cgu*(U-128) -
// cgv*(V-128), B = cy*(Y-y0) + cbu*(U-128).
struct YuvCoeffs {
  int32_t y0, cy, crv, cgu, cgv, cbu;
};

constexpr int32_t q16(double c) { return static_cast<int32_t>(c * 65536.0 + 0.5); }

constexpr YuvCoeffs make_coeffs(double kr, double kb, bool limited) {
  const double kg = 1.0 - kr - kb;
  const double ys = limited ? 255.0 / 219.0 : 1.0;
  const double cs = limited ? 255.0 / 224.0 : 1.0;
  return YuvCoeffs{limited ? 16 : 0,
                   q16(ys),
                   q16(cs * 2.0 * (1.0 - kr)),
                   q16(cs * 2.0 * (1.0 - kb) * kb / kg),
                   q16(cs * 2.0 * (1.0 - kr) * kr / kg),
                   q16(cs * 2.0 * (1.0 - kb))};
}

constexpr YuvCoeffs kCoeffs[4] = {
    make_coeffs(0.299, 0.114, true),     // kBt601Limited
    make_coeffs(0.299, 0.114, false),    // kBt601Full
    make_coeffs(0.2126, 0.0722, true),   // kBt709Limited
    make_coeffs(0.2126, 0.0722, false),  // kBt709Full
};

inline uint8_t clamp_u8(int32_t v) { return static_cast<uint8_t>(v < 0 ? 0 : (v > 255 ? 255 : v)); }

inline void yuv_pixel(const YuvCoeffs& k, int32_t y, int32_t u, int32_t v, uint8_t* out) {
  const int32_t yy = k.cy * (y - k.y0) + (1 << 15);
  const int32_t du = u - 128, dv = v - 128;
  out[0] = clamp_u8((yy + k.crv * dv) >> 16);
  out[1] = clamp_u8((yy - k.cgu * du - k.cgv * dv) >> 16);
  out[2] = clamp_u8((yy + k.cbu * du) >> 16);
}

// Packed 4:2:2; y_first: YUYV (Y0 U Y1 V), else UYVY (U Y0 V Y1).
void packed422_to_rgb(const uint8_t* src, size_t stride, int32_t w, int32_t h, YuvMatrix m,
                      bool y_first, uint8_t* rgb, size_t rgb_stride) {
  const YuvCoeffs& k = kCoeffs[static_cast<int>(m)];
  const int iy0 = y_first ? 0 : 1, iu = y_first ? 1 : 0, iy1 = y_first ? 2 : 3,
            iv = y_first ? 3 : 2;
  for (int32_t r = 0; r < h; ++r) {
    const uint8_t* s = src + static_cast<size_t>(r) * stride;
    uint8_t* o = rgb + static_cast<size_t>(r) * rgb_stride;
    int32_t x = 0;
    for (; x + 1 < w; x += 2, s += 4, o += 6) {
      yuv_pixel(k, s[iy0], s[iu], s[iv], o);
      yuv_pixel(k, s[iy1], s[iu], s[iv], o + 3);
    }
    if (x < w) yuv_pixel(k, s[iy0], s[iu], s[iv], o);  // odd width: last macropixel's Y0
  }
}

}  // namespace

const char* pixel_format_name(PixelFormat f) {
  switch (f) {
    case PixelFormat::kYuyv:
      return "YUYV";
    case PixelFormat::kUyvy:
      return "UYVY";
    case PixelFormat::kNv12:
      return "NV12";
    case PixelFormat::kRgb24:
      return "RGB24";
    case PixelFormat::kBgr24:
      return "BGR24";
    case PixelFormat::kGrey:
      return "GREY";
    case PixelFormat::kMjpeg:
      return "MJPEG";
  }
  return "?";
}

bool pixel_format_supported(PixelFormat f) {
#if DEEPTAM_HAVE_JPEG
  (void)f;
  return true;
#else
  return f != PixelFormat::kMjpeg;
#endif
}

size_t min_stride(PixelFormat format, int32_t width) {
  if (width <= 0) return 0;
  const size_t w = static_cast<size_t>(width);
  switch (format) {
    case PixelFormat::kYuyv:
    case PixelFormat::kUyvy:
      return (w + 1) / 2 * 4;
    case PixelFormat::kNv12:
      return (w + 1) / 2 * 2;  // the chroma line is the wider one
    case PixelFormat::kRgb24:
    case PixelFormat::kBgr24:
      return w * 3;
    case PixelFormat::kGrey:
      return w;
    case PixelFormat::kMjpeg:
      return 0;
  }
  return 0;
}

size_t frame_bytes(const PixelLayout& l) {
  if (l.width <= 0 || l.height <= 0 || l.format == PixelFormat::kMjpeg) return 0;
  if (l.stride < min_stride(l.format, l.width)) return 0;
  const size_t h = static_cast<size_t>(l.height);
  if (l.format == PixelFormat::kNv12) return l.stride * (h + (h + 1) / 2);
  return l.stride * h;
}

void yuv_to_rgb_pixel(YuvMatrix matrix, int y, int u, int v, uint8_t* rgb) {
  yuv_pixel(kCoeffs[static_cast<int>(matrix)], y, u, v, rgb);
}

Status convert_nv12_planes_to_rgb(const uint8_t* y, size_t y_stride, const uint8_t* uv,
                                  size_t uv_stride, int32_t w, int32_t h, YuvMatrix m, uint8_t* rgb,
                                  size_t rgb_stride) {
  if (y == nullptr || uv == nullptr || rgb == nullptr || w <= 0 || h <= 0) {
    return Status::kInvalidArgument;
  }
  const YuvCoeffs& k = kCoeffs[static_cast<int>(m)];
  for (int32_t r = 0; r < h; ++r) {
    const uint8_t* ys = y + static_cast<size_t>(r) * y_stride;
    const uint8_t* cs = uv + static_cast<size_t>(r / 2) * uv_stride;
    uint8_t* o = rgb + static_cast<size_t>(r) * rgb_stride;
    for (int32_t x = 0; x < w; ++x, o += 3) {
      const size_t c = static_cast<size_t>(x / 2) * 2;
      yuv_pixel(k, ys[x], cs[c], cs[c + 1], o);
    }
  }
  return Status::kOk;
}

#if DEEPTAM_HAVE_JPEG
namespace {

struct JpegError {
  jpeg_error_mgr mgr;
  jmp_buf jump;
};

void jpeg_error_exit(j_common_ptr cinfo) {
  longjmp(reinterpret_cast<JpegError*>(cinfo->err)->jump, 1);
}
void jpeg_silent(j_common_ptr, int) {}

// Plain C-style locals only: longjmp skips no destructor.
Status decode_jpeg(const uint8_t* data, size_t bytes, int32_t w, int32_t h, uint8_t* rgb,
                   size_t rgb_stride) {
  jpeg_decompress_struct cinfo;
  JpegError err;
  std::memset(&cinfo, 0, sizeof cinfo);
  cinfo.err = jpeg_std_error(&err.mgr);
  err.mgr.error_exit = jpeg_error_exit;
  err.mgr.emit_message = jpeg_silent;
  if (setjmp(err.jump) != 0) {
    jpeg_destroy_decompress(&cinfo);
    return Status::kInvalidArgument;
  }
  jpeg_create_decompress(&cinfo);
  // UVC MJPEG omits the Huffman tables; libjpeg-turbo then uses the standard ones (JPEG K.3).
  jpeg_mem_src(&cinfo, const_cast<unsigned char*>(data), static_cast<unsigned long>(bytes));
  if (jpeg_read_header(&cinfo, TRUE) != JPEG_HEADER_OK) {
    jpeg_destroy_decompress(&cinfo);
    return Status::kInvalidArgument;
  }
  cinfo.out_color_space = JCS_RGB;
  jpeg_start_decompress(&cinfo);
  if (static_cast<int32_t>(cinfo.output_width) != w ||
      static_cast<int32_t>(cinfo.output_height) != h || cinfo.output_components != 3) {
    jpeg_destroy_decompress(&cinfo);
    return Status::kInvalidArgument;
  }
  while (cinfo.output_scanline < cinfo.output_height) {
    JSAMPROW row = rgb + static_cast<size_t>(cinfo.output_scanline) * rgb_stride;
    jpeg_read_scanlines(&cinfo, &row, 1);
  }
  jpeg_finish_decompress(&cinfo);
  jpeg_destroy_decompress(&cinfo);
  return Status::kOk;
}

}  // namespace
#endif

Status convert_to_rgb(const PixelLayout& l, const uint8_t* data, size_t bytes, uint8_t* rgb,
                      size_t rgb_stride) {
  if (data == nullptr || rgb == nullptr || l.width <= 0 || l.height <= 0 ||
      rgb_stride < static_cast<size_t>(l.width) * 3) {
    return Status::kInvalidArgument;
  }
  const int32_t w = l.width, h = l.height;
  if (l.format == PixelFormat::kMjpeg) {
#if DEEPTAM_HAVE_JPEG
    if (bytes < 4) return Status::kInvalidArgument;
    return decode_jpeg(data, bytes, w, h, rgb, rgb_stride);
#else
    return Status::kUnsupported;
#endif
  }
  const size_t need = frame_bytes(l);
  if (need == 0 || bytes < need) return Status::kInvalidArgument;
  const size_t row = static_cast<size_t>(w) * 3;
  switch (l.format) {
    case PixelFormat::kYuyv:
    case PixelFormat::kUyvy:
      packed422_to_rgb(data, l.stride, w, h, l.matrix, l.format == PixelFormat::kYuyv, rgb,
                       rgb_stride);
      return Status::kOk;
    case PixelFormat::kNv12:
      return convert_nv12_planes_to_rgb(data, l.stride, data + l.stride * static_cast<size_t>(h),
                                        l.stride, w, h, l.matrix, rgb, rgb_stride);
    case PixelFormat::kRgb24:
      for (int32_t r = 0; r < h; ++r) {
        std::memcpy(rgb + static_cast<size_t>(r) * rgb_stride,
                    data + static_cast<size_t>(r) * l.stride, row);
      }
      return Status::kOk;
    case PixelFormat::kBgr24:
      for (int32_t r = 0; r < h; ++r) {
        const uint8_t* s = data + static_cast<size_t>(r) * l.stride;
        uint8_t* o = rgb + static_cast<size_t>(r) * rgb_stride;
        for (size_t i = 0; i < row; i += 3) {
          o[i] = s[i + 2];
          o[i + 1] = s[i + 1];
          o[i + 2] = s[i];
        }
      }
      return Status::kOk;
    case PixelFormat::kGrey:
      for (int32_t r = 0; r < h; ++r) {
        const uint8_t* s = data + static_cast<size_t>(r) * l.stride;
        uint8_t* o = rgb + static_cast<size_t>(r) * rgb_stride;
        for (int32_t x = 0; x < w; ++x, o += 3) o[0] = o[1] = o[2] = s[x];
      }
      return Status::kOk;
    case PixelFormat::kMjpeg:
      break;
  }
  return Status::kInvalidArgument;
}

}  // namespace capture
}  // namespace deeptam
