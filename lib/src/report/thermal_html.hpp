#pragma once
// The report's thermal section: offset against temperature per sensor, with the fit, and the
// coefficients with their sigma.
#include <string>

#include "imucal/input_result.hpp"

namespace imucal::detail {

std::string thermal_section(const InputResult& r, int* figure_count);

}  // namespace imucal::detail
