// The JSON the `deeptam` commands print and write, serialized by nlohmann-json (escaping,
// numbers) in the layout they have always had: ", " and ": " between items, and for documents
// one key per line. Keys keep their insertion order (ordered_json). NaN and infinities are
// written as null; bytes that are not UTF-8 (a file name) as U+FFFD.
#ifndef DEEPTAM_CLI_JSON_OUT_H_
#define DEEPTAM_CLI_JSON_OUT_H_

#include <nlohmann/json.hpp>

#include <string>

namespace deeptam {
namespace cli {

using Json = nlohmann::ordered_json;

/// `v` on one line: {"key": 1, "list": [1, 2]} (no newline at the end).
std::string json_line(const Json& v);

/// Object `v` as a document: each key on its own line (indent 2), an array of objects with
/// each object on its own line (indent 4), the rest as json_line; ends with a newline.
std::string json_document(const Json& v);

}  // namespace cli
}  // namespace deeptam

#endif  // DEEPTAM_CLI_JSON_OUT_H_
