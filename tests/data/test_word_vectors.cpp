#include <unistd.h>
#include <catch2/catch.hpp>

#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <sstream>

#include "core/error.h"
#include "data/word_vectors.h"

#ifdef GXL_HAVE_LIBFASTTEXT
#include <fasttext/fasttext.h>
#endif

namespace fs = std::filesystem;

namespace {
const std::string kWv = std::string(GXL_TESTDATA) + "/wordvec/gensim/";
const std::vector<std::string> kOov = {
    "xyzzyq", "unseenwordzz", "Gesture", "café", "naïveté", "a", "", "</s>", "ﬁnance", "über-long-hyphenated-token"};

fs::path tmpdir() {
  fs::path d = fs::temp_directory_path() / ("gxl_test_wv_" + std::to_string(::getpid()));
  fs::create_directories(d);
  return d;
}

std::vector<std::string> dict_words(const std::string& path, size_t limit) {
  // the .vec written alongside is not available for every model, so list words via our own reader's
  // file walk: dictionary entries are NUL-terminated strings after the 88-byte header prefix.
  std::vector<std::string> out;
  std::ifstream in(path, std::ios::binary);
  in.seekg(4 * 2 + 12 * 4 + 8 + 12 + 16);
  for (size_t i = 0; i < limit; ++i) {
    std::string w;
    if (!std::getline(in, w, '\0')) break;
    out.push_back(w);
    in.seekg(9, std::ios::cur);
  }
  return out;
}

// Runs the fastText CLI on `words`, returns its printed lines ("word v1 v2 ... ").
std::vector<std::string> cli_vectors(const std::string& model, const std::vector<std::string>& words) {
  auto d = tmpdir();
  {
    std::ofstream o(d / "q.txt");
    for (auto& w : words) o << w << "\n";
  }
  const std::string cmd = "fasttext print-word-vectors '" + model + "' < '" + (d / "q.txt").string() + "' > '" +
                          (d / "out.txt").string() + "' 2>/dev/null";
  std::vector<std::string> lines;
  if (std::system(cmd.c_str()) != 0) return lines;
  std::ifstream in(d / "out.txt");
  std::string l;
  while (std::getline(in, l)) lines.push_back(l);
  return lines;
}

// Our vector printed the way fastText's operator<<(Vector) does: setprecision(5), space after each.
std::string print_like_cli(const std::string& w, const std::vector<float>& v) {
  std::ostringstream os;
  os << w << " " << std::setprecision(5);
  for (float x : v) os << x << ' ';
  return os.str();
}

bool have_cli() { return std::system("command -v fasttext >/dev/null 2>&1") == 0; }

void check_against_references(const std::string& model, const std::vector<std::string>& words) {
  auto wv = gxl::WordVectors::load(model);
#ifdef GXL_HAVE_LIBFASTTEXT
  fasttext::FastText ref;
  ref.loadModel(model);
  REQUIRE(ref.getDimension() == wv->dim());
  fasttext::Vector rv(ref.getDimension());
  int mismatches = 0;
  for (const auto& w : words) {
    ref.getWordVector(rv, w);
    auto v = wv->vector(w);
    if (std::memcmp(v.data(), rv.data(), v.size() * sizeof(float)) != 0) {
      ++mismatches;
      UNSCOPED_INFO("word '" << w << "' differs from libfasttext");
    }
  }
  CHECK(mismatches == 0);
#else
  WARN("libfasttext not available: bitwise comparison skipped, CLI comparison only");
#endif
  if (!have_cli()) {
    WARN("fasttext CLI not found: CLI comparison skipped");
    return;
  }
  std::vector<std::string> printable;
  for (auto& w : words)
    if (!w.empty() && w.find_first_of(" \t\n") == std::string::npos) printable.push_back(w);
  auto lines = cli_vectors(model, printable);
  REQUIRE(lines.size() == printable.size());
  int diff = 0;
  for (size_t i = 0; i < printable.size(); ++i)
    if (print_like_cli(printable[i], wv->vector(printable[i])) != lines[i]) {
      ++diff;
      UNSCOPED_INFO("CLI: " << lines[i] << "\nours: " << print_like_cli(printable[i], wv->vector(printable[i])));
    }
  CHECK(diff == 0);
}
}  // namespace

TEST_CASE("word vectors: fastText .bin with subwords matches the reference on vocabulary and OOV words", "[wordvec]") {
  const std::string model = kWv + "lee_fasttext_new.bin";
  auto wv = gxl::WordVectors::load(model);
  CHECK(wv->dim() == 10);
  CHECK(wv->format() == "fasttext-bin");
  CHECK(wv->has_subwords());
  auto words = dict_words(model, 1763);
  REQUIRE(words.size() == 1763);
  CHECK(words[0] == "the");
  words.insert(words.end(), kOov.begin(), kOov.end());
  check_against_references(model, words);
  // OOV words are not zero (subwords), in-vocabulary words differ from their OOV-style mean
  auto v = wv->vector("xyzzyq");
  CHECK(std::any_of(v.begin(), v.end(), [](float x) { return x != 0.f; }));
}

TEST_CASE("word vectors: tiny cbow .bin (toy-model) matches the reference", "[wordvec]") {
  const std::string model = kWv + "toy-model.bin";
  auto words = dict_words(model, 22);
  REQUIRE(words.size() == 22);
  words.insert(words.end(), kOov.begin(), kOov.end());
  check_against_references(model, words);
  CHECK(gxl::WordVectors::load(model)->dim() == 5);
}

TEST_CASE("word vectors: quantised .ftz (qnorm, pruned buckets) matches the reference", "[wordvec]") {
  if (!have_cli()) {
    WARN("fasttext CLI not found: cannot build a .ftz, test skipped");
    return;
  }
  auto d = tmpdir();
  {
    std::ifstream in(kWv + "lee_background.cor");
    std::ofstream o(d / "train.txt");
    std::string l;
    for (int i = 0; std::getline(in, l); ++i) o << "__label__" << (i % 2 ? "a " : "b ") << l << "\n";
  }
  const std::string base = (d / "sup").string(), train = (d / "train.txt").string();
  const std::string cmd = "cd '" + d.string() + "' && fasttext supervised -input '" + train + "' -output '" + base +
                          "' -dim 8 -epoch 1 -minn 2 -maxn 4 -bucket 5000 -thread 1 -seed 1 -verbose 0 >/dev/null 2>&1"
                          " && fasttext quantize -input '" +
                          train + "' -output '" + base +
                          "' -qnorm -cutoff 300 -retrain -epoch 1 -dsub 3 -thread 1 -verbose 0 >/dev/null 2>&1";
  REQUIRE(std::system(cmd.c_str()) == 0);
  auto wv = gxl::WordVectors::load(base + ".ftz");
  CHECK(wv->format() == "fasttext-ftz");
  CHECK(wv->dim() == 8);
  std::vector<std::string> words = kOov;
  for (auto w : {"the", "government", "said", "Australia", "fire", "Sydney", "Afghanistan", "zzzq"}) words.push_back(w);
  auto more = dict_words(base + ".bin", 400);  // vocabulary of the unpruned model (labels come last)
  words.insert(words.end(), more.begin(), more.end());
  check_against_references(base + ".ftz", words);
  check_against_references(base + ".bin", words);
  fs::remove_all(d);
}

TEST_CASE("word vectors: fastText hash", "[wordvec]") {
  CHECK(gxl::fasttext_hash("") == 2166136261u);
#ifdef GXL_HAVE_LIBFASTTEXT
  fasttext::FastText ref;
  ref.loadModel(kWv + "toy-model.bin");
  for (std::string s : {"<ab", "café>", "\xff\x80z", "hello"})
    CHECK(gxl::fasttext_hash(s) == ref.getDictionary()->hash(s));
#endif
}

TEST_CASE("word vectors: text .vec, GloVe and word2vec binary", "[wordvec]") {
  auto vec = gxl::WordVectors::load(kWv + "lee_fasttext.vec");
  CHECK(vec->format() == "vec");
  CHECK(vec->dim() == 10);
  {
    std::ifstream in(kWv + "lee_fasttext.vec");
    std::string header, w;
    std::getline(in, header);
    in >> w;
    std::vector<float> want(10);
    for (auto& x : want) in >> x;
    CHECK(vec->vector(w) == want);
  }
  CHECK(vec->vector("definitely-not-a-word") == std::vector<float>(10, 0.f));

  auto glove = gxl::WordVectors::load(kWv + "test_glove.txt");
  CHECK(glove->format() == "glove");
  REQUIRE(glove->dim() == 50);
  CHECK(glove->vector("the")[0] == 0.418f);
  CHECK(glove->vector("The")[1] == 0.24968f);  // lower-case fallback

  auto d = tmpdir();
  {
    std::ofstream o(d / "w2v.bin", std::ios::binary);
    o << "2 3\n";
    float a[3] = {1.5f, -2.f, 3.25f}, b[3] = {0.f, 1e-3f, -7.f};
    o << "alpha ";
    o.write(reinterpret_cast<char*>(a), 12);
    o << "\n";
    o << "beta ";
    o.write(reinterpret_cast<char*>(b), 12);
    o << "\n";
  }
  auto w2v = gxl::WordVectors::load((d / "w2v.bin").string());
  CHECK(w2v->format() == "word2vec-bin");
  CHECK(w2v->vector("alpha") == std::vector<float>{1.5f, -2.f, 3.25f});
  CHECK(w2v->vector("beta") == std::vector<float>{0.f, 1e-3f, -7.f});
  auto euc = gxl::WordVectors::load(kWv + "euclidean_vectors.bin");
  CHECK(euc->format() == "word2vec-bin");
  CHECK(euc->dim() == 10);

  std::unordered_set<std::string> only = {"the"};
  auto small = gxl::WordVectors::load(kWv + "test_glove.txt", &only);
  CHECK(small->vector("the")[0] == 0.418f);
  CHECK(small->vector("of") == std::vector<float>(50, 0.f));
  fs::remove_all(d);
}

TEST_CASE("word vectors: damaged files are errors naming file and field", "[wordvec]") {
  auto d = tmpdir();
  std::ifstream in(kWv + "toy-model.bin", std::ios::binary);
  std::string all((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::ofstream(d / "cut.bin", std::ios::binary) << all.substr(0, all.size() / 2);
  CHECK_THROWS_WITH(gxl::WordVectors::load((d / "cut.bin").string()),
                    Catch::Contains("cut.bin") && Catch::Contains("truncated"));
  std::string v13 = all;
  v13[4] = 13;
  std::ofstream(d / "v13.bin", std::ios::binary) << v13;
  CHECK_THROWS_WITH(gxl::WordVectors::load((d / "v13.bin").string()), Catch::Contains("version"));
  std::ofstream(d / "bad.vec") << "2 3\nfoo 1 2 3\nbar 1 x 3\n";
  CHECK_THROWS_WITH(gxl::WordVectors::load((d / "bad.vec").string()), Catch::Contains("bad.vec':3"));
  fs::remove_all(d);
}

TEST_CASE("word vectors: text features put each word's vector on the frames at its centre", "[wordvec]") {
  auto wv = gxl::WordVectors::load(kWv + "toy-model.bin");
  std::vector<gxl::Word> words = {{0.1, 0.3, "night"}, {1.0, 1.1, "xyzzy"}};
  auto f = gxl::text_features(words, 40, *wv);
  REQUIRE(f.size() == 40u * 5u);
  auto night = wv->vector("night"), oov = wv->vector("xyzzy");
  for (int k = 0; k < 40; ++k) {
    std::vector<float> row(f.begin() + k * 5, f.begin() + (k + 1) * 5);
    const double c = (k + 0.5) / 30;
    if (c >= 0.1 && c < 0.3)
      CHECK(row == night);
    else if (c >= 1.0 && c < 1.1)
      CHECK(row == oov);
    else
      CHECK(row == std::vector<float>(5, 0.f));
  }
}
