#pragma once
// Internal: the two link kinds' openers (open_link picks one).

#include "imucal/link.hpp"

namespace imucal {

Expected<std::unique_ptr<Link>> open_serial(const LinkSpec& spec);
Expected<std::unique_ptr<Link>> open_udp(const LinkSpec& spec);

}  // namespace imucal
