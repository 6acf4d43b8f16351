#pragma once
/// @file report_html.hpp
/// The HTML report of one input and the summary over several.

#include <string>
#include <vector>

#include "imucal/export.hpp"
#include "imucal/input_result.hpp"

namespace imucal {

/// A self-contained HTML report of one input (inline SVG, no scripts).
IMUCAL_EXPORT std::string html_report(const InputResult& result);
/// The summary page over several inputs: one row per input and calibrated sensor, and the
/// spread of each parameter across inputs. `links[i]` is the report file of results[i].
IMUCAL_EXPORT std::string html_summary(const std::vector<InputResult>& results, const std::vector<std::string>& links);

}  // namespace imucal
