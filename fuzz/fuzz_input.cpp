// libFuzzer target for the input loader (examples/common/input.hpp, fracturing_case.hpp): any bytes,
// parsed as JSON and read as a hydraulic-fracturing case, must give a case or an InputError. Another
// exception (a nlohmann type error, say), a crash or a sanitizer report is a finding. The seed corpus is
// fuzz/corpus/fuzz_input (a valid case).
#include "common/fracturing_case.hpp"

#include <cstddef>
#include <cstdint>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const nlohmann::json j = nlohmann::json::parse(data, data + size, nullptr, false);
  if (j.is_discarded()) {
    return 0;  // not JSON: read_json_file reports the parser's message
  }
  try {
    (void)breccia::examples::read_fracturing_case(j, "fuzz.json");
  } catch (const breccia::InputError&) {
  }
  return 0;
}
