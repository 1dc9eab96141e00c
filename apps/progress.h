// Progress: a one-line progress report with ETA for long loops (generate --batch, train).
// Contract:
// - Progress(total, label) prints nothing; update(done, extra) reports done/total, percent, elapsed time
//   and an ETA from the mean rate so far, plus `extra` (e.g. "loss 0.31").
// - On a terminal (isatty of the stream) the line is redrawn in place (\r + clear to end of line), at most
//   ~10 times a second; otherwise each update is a plain line, at most one per `plain_interval` seconds
//   (the first and the last are always printed), so logs stay short.
// - note(text) prints a full line without breaking the bar (the bar is redrawn on the next update).
// - finish() ends the line with a final summary; the destructor calls it if needed.
// - total <= 0 means unknown: no percent, no ETA.
#pragma once
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <string>

namespace gxl::app {

class Progress {
 public:
  Progress(int64_t total, std::string label, std::FILE* out = stdout, double plain_interval = 5.0);
  ~Progress();
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;

  void update(int64_t done, const std::string& extra = "");
  void note(const std::string& text);
  void finish();

  bool tty() const { return tty_; }
  void set_tty(bool on) { tty_ = on; }  // tests force either mode
  // "1:02:03", "4:05" or "7.2s"
  static std::string format_seconds(double s);
  // The line update() prints (without \r or newline), for a given elapsed time.
  std::string line(int64_t done, const std::string& extra, double elapsed) const;

 private:
  double elapsed() const;
  int64_t total_;
  std::string label_;
  std::FILE* out_;
  double plain_interval_;
  bool tty_ = false;
  bool open_line_ = false;  // a redrawn line is on screen without its newline
  bool finished_ = false;
  int64_t done_ = 0;
  int64_t printed_ = -1;  // done count of the last plain line (finish does not repeat it)
  std::string extra_;
  double last_print_ = -1e9;
  std::chrono::steady_clock::time_point start_;
};

}  // namespace gxl::app
