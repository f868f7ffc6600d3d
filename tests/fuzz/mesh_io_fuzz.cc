// libFuzzer target: OFF and OBJ mesh files as `covplan map --mesh` reads them.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "covplan/mesh/mesh_io.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  (void)covplan::ParseOff(text);
  (void)covplan::ParseObj(text);
  return 0;
}
