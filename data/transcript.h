// Word-level transcripts and their alignment to motion frames.
// Formats: GENEA .tsv ("start<TAB>end<TAB>text", seconds, no header; runs of spaces are accepted as
// separators too) and Praat TextGrid (short and long text formats, UTF-8/ASCII).
// Contract: a line/interval holding n words splits its interval into n equal parts; the characters
// , . ! ? ; : " ( ) [ ] { } are stripped and leading/trailing apostrophes removed; empty texts and
// silence marks ("sil", "sp", "spn", "<eps>", "<sil>") are no word. An empty file is valid (no words).
// GENEA transcript markers (docs/features.md): a token of only '#' ("#", "###": laughter) becomes the word
// "laughter"; the unintelligible-word mark "(?)" is no word (its frames get no text vector; the audio keeps
// the speech). Fillers ("um.", "uh") stay words.
// A TSV line with fewer than three fields is skipped with a warning "FILE:LINE: ..." (to `warnings`, or
// stderr when none is given), as the official baseline skips it. Other malformed input (non-numeric time,
// end before start, bad TextGrid structure) throws gxl::Error "FILE:LINE: ...". Frame k (centre (k+0.5)/fps) gets the
// word whose [start, end) contains its centre - each frame is decided on its own, so short words never delay later
// ones.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

namespace gxl {

struct Word {
  double start = 0, end = 0;  // seconds
  std::string text;
};

std::vector<Word> read_tsv(const std::string& path, std::vector<std::string>* warnings = nullptr);
// tier: name of the interval tier to read; empty picks "words" (any case) or else the first interval tier.
std::vector<Word> read_textgrid(const std::string& path, const std::string& tier = "");
// Dispatch on extension: .TextGrid/.textgrid -> read_textgrid, anything else -> read_tsv.
std::vector<Word> read_transcript(const std::string& path, std::vector<std::string>* warnings = nullptr);

// Punctuation stripping and markers as described above; returns "" for silence marks and "(?)".
std::string clean_word(const std::string& token);

// Per frame, the index into `words` of the word spoken at its centre, or -1 (silence).
std::vector<int> align_words(const std::vector<Word>& words, int64_t frames, int fps = 30);

// Writes words as a GENEA .tsv (one word per line, %.3f seconds), atomically.
void write_tsv(const std::string& path, const std::vector<Word>& words);

}  // namespace gxl
