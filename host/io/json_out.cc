#include "host/io/json_out.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>

namespace deeptam {
namespace io {
namespace {

std::string scalar(const Json& v) { return v.dump(-1, ' ', false, Json::error_handler_t::replace); }

void append_line(const Json& v, std::string* o) {
  if (v.is_object()) {
    *o += '{';
    const char* sep = "";
    for (auto it = v.begin(); it != v.end(); ++it) {
      *o += sep + scalar(Json(it.key())) + ": ";
      append_line(it.value(), o);
      sep = ", ";
    }
    *o += '}';
  } else if (v.is_array()) {
    *o += '[';
    const char* sep = "";
    for (const Json& e : v) {
      *o += sep;
      append_line(e, o);
      sep = ", ";
    }
    *o += ']';
  } else {
    *o += scalar(v);
  }
}

bool array_of_objects(const Json& v) {
  if (!v.is_array() || v.empty()) return false;
  for (const Json& e : v) {
    if (!e.is_object()) return false;
  }
  return true;
}

}  // namespace

std::string json_line(const Json& v) {
  std::string o;
  append_line(v, &o);
  return o;
}

std::string json_document(const Json& v) {
  if (!v.is_object()) return json_line(v) + "\n";
  std::string o = "{";
  const char* sep = "\n";
  for (auto it = v.begin(); it != v.end(); ++it) {
    o += sep + std::string("  ") + scalar(Json(it.key())) + ": ";
    if (array_of_objects(it.value())) {
      o += '[';
      const char* esep = "\n";
      for (const Json& e : it.value()) {
        o += esep + std::string("    ") + json_line(e);
        esep = ",\n";
      }
      o += "\n  ]";
    } else {
      append_line(it.value(), &o);
    }
    sep = ",\n";
  }
  return o + "\n}\n";
}

Json json_number(double v, const char* format) {
  if (!std::isfinite(v)) return nullptr;
  char b[64];
  std::snprintf(b, sizeof b, format, v);
  const double d = std::strtod(b, nullptr);
  // A whole number as printf's %g writes it ("1", not "1.0").
  if (std::trunc(d) == d && std::fabs(d) < 9007199254740992.0) return static_cast<int64_t>(d);
  return d;
}

Json json_measured(double v, const char* format) {
  return v > 0 ? json_number(v, format) : Json(nullptr);
}

std::string measured_text(double v, const char* format) {
  if (!(v > 0) || !std::isfinite(v)) return "null";
  char b[64];
  std::snprintf(b, sizeof b, format, v);
  return b;
}

}  // namespace io
}  // namespace deeptam
