// The JSON that the `deeptam` commands print and write (cli/, bench/, quant/'s reports),
// serialized by nlohmann-json (escaping, numbers) in the layout they have always had: ", " and
// ": " between items, and for documents one key per line. Keys keep their insertion order
// (ordered_json). NaN and infinities are written as null; bytes that are not UTF-8 (a file
// name) as U+FFFD.
#ifndef DEEPTAM_HOST_IO_JSON_OUT_H_
#define DEEPTAM_HOST_IO_JSON_OUT_H_

#include <nlohmann/json.hpp>

#include <string>

namespace deeptam {
namespace io {

using Json = nlohmann::ordered_json;

/// `v` on one line: {"key": 1, "list": [1, 2]} (no newline at the end).
std::string json_line(const Json& v);

/// Object `v` as a document: each key on its own line (indent 2), an array of objects with
/// each object on its own line (indent 4), the rest as json_line; ends with a newline.
std::string json_document(const Json& v);

/// `v` with the precision printf's `format` gives it (e.g. "%.4g": four significant digits),
/// so that a figure carries no more digits than it has meaning; a whole number is written
/// without a fraction ("1", as %g does); null when `v` is not finite.
Json json_number(double v, const char* format = "%.17g");

/// json_number, and null also when `v` <= 0: a time or rate that was not measured.
Json json_measured(double v, const char* format = "%.4g");

/// The same figure in a text table: json_measured's digits, or "null" when not measured.
std::string measured_text(double v, const char* format = "%.4g");

}  // namespace io
}  // namespace deeptam

#endif  // DEEPTAM_HOST_IO_JSON_OUT_H_
