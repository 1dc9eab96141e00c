// Audio through libsndfile (WAV, FLAC, OGG: the format comes from the content).
#include "core/error.h"
#include "data/audio.h"
#include "fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string p = gxl::fuzz::input_file(data, size, ".wav");
  try {
    gxl::Audio a = gxl::read_audio_at(p, 16000);
    (void)a;
  } catch (const gxl::Error&) {
  }
  return 0;
}
