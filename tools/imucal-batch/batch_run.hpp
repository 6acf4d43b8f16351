#pragma once
// imucal-batch's run over its inputs: jobs in parallel, tables in input order, JSON and the
// HTML report written.

#include <string>
#include <vector>

#include "batch_cli.hpp"

namespace imucal::batch {

/// Runs every input (a.jobs at a time), writes each one's JSON to json_paths[i] and prints its
/// table to `text_out` in input order. Returns the results.
std::vector<JobResult> run_inputs(const Registry& registry, const CliArgs& a, const JobOptions& jo,
                                  const std::vector<std::string>& json_paths, std::ostream& text_out);

/// The HTML report (one input: its page; several: a page each and the summary). False if a
/// file could not be written.
bool write_report(const CliArgs& a, const std::vector<JobResult>& results);

}  // namespace imucal::batch
