// The libcamera-typed, hardware-free half of LibcameraSource: format mapping and validation of
// a stream configuration, testable without a camera (tests/capture/libcamera_test.cc).
#ifndef DEEPTAM_PORTS_CAPTURE_LIBCAMERA_LIBCAMERA_CONFIG_H_
#define DEEPTAM_PORTS_CAPTURE_LIBCAMERA_LIBCAMERA_CONFIG_H_

#include <cstddef>

#include <libcamera/camera.h>
#include <libcamera/pixel_format.h>
#include <libcamera/stream.h>

#include "deeptam/status.h"
#include "ports/capture/frame_source.h"
#include "ports/capture/v4l2/pixel_convert.h"

namespace deeptam {
namespace capture {
namespace libcam {

/// The converter format of a libcamera pixel format (DRM fourcc names: libcamera RGB888 is
/// B,G,R in memory, BGR888 is R,G,B). False for formats the sources do not convert.
bool pixel_format_of_libcamera(const libcamera::PixelFormat& f, PixelFormat* out);

/// The preferred formats, best first (no conversion cost first).
const libcamera::PixelFormat* preferred_libcamera_formats(int* count);

/// Checks a configuration after CameraConfiguration::validate() returned `status`:
/// Invalid -> kInvalidArgument "configuration invalid"; a pixel format the adapter cannot
/// convert (validate() may substitute one) -> kUnsupported; a size differing from a valid
/// `calibration` -> kInvalidArgument; stride or frameSize too small for the format ->
/// kDeviceError. On kOk fills *layout (YUV matrix from the colour space: Rec.709 -> BT.709,
/// otherwise BT.601; full range for the sYCC/JPEG space). `error` gets "what" without prefix.
Status check_stream_config(const libcamera::StreamConfiguration& cfg,
                           libcamera::CameraConfiguration::Status status,
                           const Calibration& calibration, PixelLayout* layout, char* error,
                           size_t error_size);

}  // namespace libcam
}  // namespace capture
}  // namespace deeptam

#endif  // DEEPTAM_PORTS_CAPTURE_LIBCAMERA_LIBCAMERA_CONFIG_H_
