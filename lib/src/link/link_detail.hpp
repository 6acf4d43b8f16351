#pragma once
// Internal: the two link kinds' openers (open_link picks one).

#include <filesystem>
#include <string>
#include <vector>

#include "imucal/link.hpp"

namespace imucal {

Expected<std::unique_ptr<Link>> open_serial(const LinkSpec& spec);
Expected<std::unique_ptr<Link>> open_udp(const LinkSpec& spec);

/// Other processes (name and pid) with a descriptor whose /proc link reads `target` (a device
/// path, or "socket:[inode]").
std::vector<std::string> processes_with_fd_to(const std::filesystem::path& target);

}  // namespace imucal
