#pragma once
// The result JSON's "compasses" object (several compasses: consistency, trust, priority,
// rotation) and a calibration's "heading" (against the log's yaw).
#include <nlohmann/json.hpp>

#include "imucal/input_result.hpp"

namespace imucal::detail {

nlohmann::ordered_json compasses_json(const CompassReport& r);
nlohmann::ordered_json heading_json(const HeadingReport& h);

}  // namespace imucal::detail
