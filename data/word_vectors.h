// Word embeddings for text features. Formats (detected from the content, not only the name):
//  - fastText .bin / .ftz (magic 793712314, version 11/12): own reader; a word's vector is the mean of
//    its input row and its character n-gram rows, OOV words use n-grams only - bit-identical to
//    `fasttext print-word-vectors` / FastText::getWordVector, including the quantised .ftz product
//    quantizer and pruned n-gram buckets. The file is memory-mapped and rows are read on demand, so
//    the 7 GB crawl model costs only its dictionary in RAM.
//  - text: fastText/word2vec .vec ("N D" header) or GloVe (no header); word2vec C binary ("N D\n" then
//    "word " + D float32 per row). Unknown words: exact match, then the lower-cased word, else zeros.
// Contract: dim() is Dt, taken from the file (at most 100000). Bad or truncated files throw gxl::Error naming
// the file and the field or line; every count is checked against the bytes that follow before it sizes
// anything. Rows are copied out with memcpy (real files store them at odd offsets). A fastText bucket count
// of 0 means no n-gram rows.
#pragma once
#include <cstdint>
#include <memory>
#include <string>
#include <unordered_map>
#include <unordered_set>
#include <vector>

#include "data/transcript.h"

namespace gxl {

class WordVectors {
 public:
  // only: for text/word2vec formats, keep just these words (and their lower-case forms), so a
  // 2M-word .vec needs memory for the words of the dataset only. Ignored for fastText binaries.
  static std::unique_ptr<WordVectors> load(const std::string& path,
                                           const std::unordered_set<std::string>* only = nullptr);
  virtual ~WordVectors() = default;
  virtual int dim() const = 0;
  virtual std::string format() const = 0;  // "fasttext-bin", "fasttext-ftz", "vec", "glove", "word2vec-bin"
  virtual bool has_subwords() const = 0;
  // Vector of `word`, dim() floats.
  virtual std::vector<float> vector(const std::string& word) const = 0;
};

// fastText's n-gram hash (FNV-1a over sign-extended bytes), exposed for tests.
uint32_t fasttext_hash(const std::string& s);

// [frames, dim] row-major: each frame holds the vector of the word at its centre (align_words),
// zeros in silence. Each distinct word is looked up once.
std::vector<float> text_features(const std::vector<Word>& words, int64_t frames, const WordVectors& wv, int fps = 30);

}  // namespace gxl
