#pragma once
// imucal-batch's text output.

#include <string>
#include <vector>

#include "batch_job.hpp"

namespace imucal::batch {

/// Warnings after a table: the first five, all with `verbose`.
std::string warnings_text(const std::string& path, const std::vector<std::string>& w, bool verbose);
/// The table of one input: field, each calibration with its judgement, dip, files written,
/// failures, warnings; -v adds timings, solver details, feature points and holds.
std::string result_text(const InputResult& r, const JobResult& jr, const JobOptions& options);

}  // namespace imucal::batch
