#pragma once
/// @file version.hpp
/// imucal's version.

#include <string_view>

#include "imucal/export.hpp"

namespace imucal {

/// imucal's version string.
IMUCAL_EXPORT std::string_view version();

}  // namespace imucal
