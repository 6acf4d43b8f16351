#pragma once
// The report's flight figures of a magnetometer (field residual along the flight before and
// after, heading against the log's yaw, interference against current) and the compass check.
#include <string>

#include "imucal/input_result.hpp"

namespace imucal::detail {

/// The heading paragraph and the flight figures of one magnetometer; empty when it has none.
std::string flight_figures_html(const SensorResult& s, const std::string& name, int* figure_count);
/// "Compasses" section: pairwise figures, rotation search, trust and priority.
std::string compasses_section(const InputResult& r);

}  // namespace imucal::detail
