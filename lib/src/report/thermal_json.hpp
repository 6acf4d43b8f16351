#pragma once
// The result JSON's "thermal" object: why the fit ran, each fit (polynomial, sigma, blocks)
// and the sensors refused.
#include <nlohmann/json.hpp>

#include "imucal/input_result.hpp"

namespace imucal::detail {

nlohmann::ordered_json thermal_json(const InputResult& r);

}  // namespace imucal::detail
