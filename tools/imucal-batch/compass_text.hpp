#pragma once
// imucal-batch's text of the compass check (several compasses) and of a compass's heading
// against the log's yaw.
#include <string>

#include "imucal/input_result.hpp"

namespace imucal::batch {

/// "    heading against the log's yaw: ..." for one magnetometer; empty when there is none.
std::string heading_text(const SensorResult& s);
/// The "compasses:" block of an input; empty when there is no check.
std::string compasses_text(const InputResult& r);

}  // namespace imucal::batch
