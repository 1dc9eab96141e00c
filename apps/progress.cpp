#include "apps/progress.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>

namespace gxl::app {

Progress::Progress(int64_t total, std::string label, std::FILE* out, double plain_interval)
    : total_(total),
      label_(std::move(label)),
      out_(out),
      plain_interval_(plain_interval),
      start_(std::chrono::steady_clock::now()) {
  tty_ = out_ && ::isatty(::fileno(out_));
}

Progress::~Progress() {
  if (!finished_) finish();
}

double Progress::elapsed() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
}

std::string Progress::format_seconds(double s) {
  if (!std::isfinite(s) || s < 0) return "?";
  char buf[32];
  if (s < 60) {
    std::snprintf(buf, sizeof buf, "%.1fs", s);
  } else {
    const long t = long(std::lround(s));
    if (t >= 3600)
      std::snprintf(buf, sizeof buf, "%ld:%02ld:%02ld", t / 3600, (t / 60) % 60, t % 60);
    else
      std::snprintf(buf, sizeof buf, "%ld:%02ld", t / 60, t % 60);
  }
  return buf;
}

std::string Progress::line(int64_t done, const std::string& extra, double el) const {
  char buf[160];
  std::string s = label_;
  if (total_ > 0) {
    const int64_t d = std::clamp<int64_t>(done, 0, total_);
    const double frac = double(d) / double(total_);
    constexpr int kWidth = 24;
    const int filled = int(frac * kWidth);
    s += " [" + std::string(size_t(filled), '#') + std::string(size_t(kWidth - filled), '.') + "]";
    // ETA from the mean rate so far; unknown until something is done.
    const std::string eta = d > 0 ? format_seconds(el * double(total_ - d) / double(d)) : "?";
    std::snprintf(buf, sizeof buf, " %lld/%lld %5.1f%% %s elapsed, eta %s", (long long)done, (long long)total_,
                  100.0 * frac, format_seconds(el).c_str(), eta.c_str());
  } else {
    std::snprintf(buf, sizeof buf, " %lld done, %s elapsed", (long long)done, format_seconds(el).c_str());
  }
  s += buf;
  if (!extra.empty()) s += "  " + extra;
  return s;
}

void Progress::update(int64_t done, const std::string& extra) {
  if (!out_) return;
  done_ = done;
  extra_ = extra;
  const double el = elapsed();
  const bool last = total_ > 0 && done >= total_;
  const double interval = tty_ ? 0.1 : plain_interval_;
  if (!last && el - last_print_ < interval) return;
  last_print_ = el;
  if (tty_) {
    std::fprintf(out_, "\r%s\033[K", line(done, extra, el).c_str());
    open_line_ = true;
  } else {
    std::fprintf(out_, "%s\n", line(done, extra, el).c_str());
    printed_ = done;
  }
  std::fflush(out_);
}

void Progress::note(const std::string& text) {
  if (!out_) return;
  if (open_line_) std::fprintf(out_, "\r\033[K");
  std::fprintf(out_, "%s\n", text.c_str());
  open_line_ = false;
  // the bar comes back at the next update
  last_print_ = -1e9;
  std::fflush(out_);
}

void Progress::finish() {
  if (finished_) return;
  finished_ = true;
  if (!out_) return;
  const std::string l = line(done_, extra_, elapsed());
  if (tty_)
    std::fprintf(out_, "\r%s\033[K\n", l.c_str());
  else if (printed_ != done_)
    std::fprintf(out_, "%s\n", l.c_str());
  open_line_ = false;
  std::fflush(out_);
}

}  // namespace gxl::app
