#pragma once
/// @file result_json.hpp
/// Result documents as JSON (docs/json-schema.md) and back.

#include <string>
#include <string_view>

#include "imucal/expected.hpp"
#include "imucal/export.hpp"
#include "imucal/field_model.hpp"
#include "imucal/input_result.hpp"

namespace imucal {

/// The expected field as JSON (imucal-batch --field): F_nT, H_nT, X_nT, Y_nT, Z_nT, I_deg,
/// D_deg, g_mps2, model, date.
IMUCAL_EXPORT std::string field_to_json(const ExpectedField& f, const GeoPosition& p, int indent = 2);

/// The JSON document of docs/json-schema.md (keys stable, numbers at full precision).
IMUCAL_EXPORT std::string to_json(const InputResult& result, int indent = 2);
/// A result document back from its JSON (to_json's output, or a Python result dict dumped):
/// per calibration the sensor, model, M, b, units, normalisation, target, parameters ± 1σ and
/// device, which is what the exporters and brief() need. Errors name the key that is wrong.
IMUCAL_EXPORT Expected<InputResult> result_from_json(std::string_view json);
/// Text from an input that is not valid UTF-8 (a warning quoting a damaged file, a log's
/// stream name) is replaced by U+FFFD, and the document's warnings say so. `utf8_replaced`
/// (may be null) is set when that happened, so that the caller can warn too.
IMUCAL_EXPORT std::string to_json(const InputResult& result, int indent, bool* utf8_replaced);
/// The warning added then.
inline constexpr const char* kUtf8ReplacedWarning =
    "some text of the input is not valid UTF-8: it was replaced by U+FFFD in this JSON";

}  // namespace imucal
