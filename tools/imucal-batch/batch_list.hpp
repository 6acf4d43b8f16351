#pragma once
// imucal-batch --list.

#include "batch_job.hpp"

namespace imucal::batch {

/// What `rec` holds, per stream (count, rate, mean, sd, calibrated or raw), its parameters and
/// fixes: text into jr->text, JSON into jr->list_json.
void list_streams(const Recording& rec, const InputResult& r, const JobOptions& options, JobResult* jr);

}  // namespace imucal::batch
