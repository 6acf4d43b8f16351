#pragma once
// imucal-batch --combine: every input into one result, written once.

#include "batch_cli.hpp"

namespace imucal::batch {

/// Checks the files the combined run writes (--json or --out DIR/<stem>-combined.json, the
/// exports, --report), runs calibrate_combined and writes them; returns the exit status. A log
/// that cannot be combined writes nothing.
int run_combine(const Registry& registry, const CliArgs& a, const JobOptions& jo);

}  // namespace imucal::batch
