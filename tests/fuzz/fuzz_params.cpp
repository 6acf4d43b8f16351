// libFuzzer target: parameter files as users pass them to --decal-params (QGC .params,
// ArduPilot .param, name=value text), then the firmware calibrations built from them and undone.
// Any crash, hang or sanitizer report is a finding; a refused file is an answer.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "fuzz_support.hpp"
#include "imucal/imucal.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  auto params = imucal::parse_param_text(text, "fuzz");
  if (params) (void)imucal::fuzz::undo_firmware_calibrations(*params);
  return 0;
}
