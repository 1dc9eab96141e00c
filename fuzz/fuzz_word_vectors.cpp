// Word vectors: fastText .bin/.ftz, .vec/GloVe text, word2vec binary (detected from the content), then
// lookups of known, unknown and sub-word-only words.
#include "core/error.h"
#include "data/word_vectors.h"
#include "fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string p = gxl::fuzz::input_file(data, size, ".bin");
  try {
    auto wv = gxl::WordVectors::load(p);
    for (const char* w : {"the", "</s>", "zzqx", "a", "Australia", "\xc3\xa9t\xc3\xa9"}) {
      const auto v = wv->vector(w);
      if (int(v.size()) != wv->dim()) abort();
    }
  } catch (const gxl::Error&) {
  }
  return 0;
}
