// libFuzzer target: parameter files as users pass them to --decal-params (QGC .params,
// ArduPilot .param, name=value text), checked as --decal-params checks them, then the firmware
// calibrations built from them and undone.
// Any crash, hang or sanitizer report is a finding; a refused file is an answer.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "fuzz_support.hpp"
#include "imucal/imucal.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  auto file = imucal::parse_param_file(text, "fuzz");
  if (!file) return 0;
  // As --decal-params checks it: the only vehicle, or the first one named.
  auto checked = imucal::check_decal_params(*file, file->vehicles.size() > 1 ? file->vehicles.front() : -1);
  if (checked) (void)imucal::fuzz::undo_firmware_calibrations(checked->params);
  return 0;
}
