// BVH reader; whatever it accepts must survive the writer and read back with the same shape.
#include <string_view>

#include "core/error.h"
#include "data/bvh.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  gxl::Bvh b;
  try {
    b = gxl::parse_bvh(std::string_view(reinterpret_cast<const char*>(data), size), "fuzz.bvh");
  } catch (const gxl::Error&) {
    return 0;
  }
  const std::string text = gxl::format_bvh(b);
  const gxl::Bvh r = gxl::parse_bvh(text, "roundtrip.bvh");
  if (r.num_frames != b.num_frames || r.num_channels != b.num_channels || r.nodes.size() != b.nodes.size()) abort();
  (void)b.fps();
  return 0;
}
