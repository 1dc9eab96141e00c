#include "data/bvh.h"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>

#include "core/atomic_file.h"
#include "core/error.h"

namespace gxl {

const char* channel_name(BvhChannel c) {
  static const char* const names[] = {"Xposition", "Yposition", "Zposition", "Xrotation", "Yrotation", "Zrotation"};
  return names[int(c)];
}

bool BvhNode::has_position() const {
  for (auto c : channels)
    if (is_position(c)) return true;
  return false;
}

int BvhNode::rotation_count() const {
  int n = 0;
  for (auto c : channels) n += !is_position(c);
  return n;
}

EulerOrder BvhNode::rotation_order() const {
  EulerOrder o;
  int n = 0, seen = 0;
  for (auto c : channels)
    if (!is_position(c)) {
      o.axis[n++] = channel_axis(c);
      seen |= 1 << channel_axis(c);
    }
  for (int a = 0; a < 3; ++a)
    if (!(seen & (1 << a))) o.axis[n++] = a;
  return o;
}

std::vector<int> Bvh::joint_nodes() const {
  std::vector<int> j;
  for (int i = 0; i < int(nodes.size()); ++i)
    if (!nodes[i].end_site) j.push_back(i);
  return j;
}

int Bvh::num_joints() const { return int(joint_nodes().size()); }

int Bvh::fps() const { return int(std::lround(1.0 / frame_time)); }

Vec3 Bvh::local_translation(int n, int t) const {
  const BvhNode& nd = nodes[n];
  Vec3 p = nd.offset;
  const double* f = frame(t) + nd.first_channel;
  for (size_t c = 0; c < nd.channels.size(); ++c)
    if (is_position(nd.channels[c])) p[channel_axis(nd.channels[c])] = f[c];
  return p;
}

Vec3 Bvh::euler(int n, int t) const {
  const BvhNode& nd = nodes[n];
  Vec3 e{0, 0, 0};
  const double* f = frame(t) + nd.first_channel;
  int k = 0;
  for (size_t c = 0; c < nd.channels.size(); ++c)
    if (!is_position(nd.channels[c])) e[k++] = f[c];
  return e;
}

Mat3 Bvh::local_rotation(int n, int t) const {
  if (nodes[n].end_site) return Mat3::Identity();
  return euler_to_matrix(euler(n, t), nodes[n].rotation_order());
}

void Bvh::layout_channels() {
  int c = 0;
  for (auto& n : nodes) {
    n.first_channel = c;
    c += int(n.channels.size());
  }
  num_channels = c;
}

// ---------------------------------------------------------------------------------------------
namespace {

class Lexer {
 public:
  Lexer(std::string_view text, const std::string& source) : s_(text), src_(source) {}

  // Next whitespace-separated token, or empty at end of input.
  std::string_view next() {
    if (pending_brace_) {
      pending_brace_ = false;
      return "{";
    }
    skip_ws();
    size_t b = pos_;
    while (pos_ < s_.size() && !is_ws(s_[pos_])) ++pos_;
    tok_line_ = line_;
    return s_.substr(b, pos_ - b);
  }
  // Rest of the current line, trimmed (names may contain spaces or odd characters).
  std::string rest_of_line() {
    while (pos_ < s_.size() && (s_[pos_] == ' ' || s_[pos_] == '\t')) ++pos_;
    size_t b = pos_;
    while (pos_ < s_.size() && s_[pos_] != '\n' && s_[pos_] != '\r') ++pos_;
    size_t e = pos_;
    while (e > b && (s_[e - 1] == ' ' || s_[e - 1] == '\t')) --e;
    // "JOINT name {" on one line: the brace belongs to the grammar, not the name.
    if (e > b && s_[e - 1] == '{') {
      pending_brace_ = true;
      --e;
      while (e > b && (s_[e - 1] == ' ' || s_[e - 1] == '\t')) --e;
    }
    tok_line_ = line_;
    return std::string(s_.substr(b, e - b));
  }
  std::string_view line_rest_raw() {  // for motion: the current line, untrimmed; advances past it
    size_t b = pos_;
    while (pos_ < s_.size() && s_[pos_] != '\n') ++pos_;
    std::string_view r = s_.substr(b, pos_ - b);
    if (pos_ < s_.size()) {
      ++pos_;
      ++line_;
    }
    return r;
  }
  void skip_to_line_end() {  // consume spaces up to and including the current newline
    while (pos_ < s_.size() && (s_[pos_] == ' ' || s_[pos_] == '\t' || s_[pos_] == '\r')) ++pos_;
    if (pos_ < s_.size() && s_[pos_] == '\n') {
      ++pos_;
      ++line_;
    }
  }
  bool at_end() const { return pos_ >= s_.size(); }
  int line() const { return line_; }
  int tok_line() const { return tok_line_; }
  const std::string& src() const { return src_; }

  [[noreturn]] void error(int line, const std::string& what) const { fail(src_, ":", line, ": ", what); }

 private:
  static bool is_ws(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\f' || c == '\v'; }
  void skip_ws() {
    while (pos_ < s_.size() && is_ws(s_[pos_])) {
      if (s_[pos_] == '\n') ++line_;
      ++pos_;
    }
  }
  std::string_view s_;
  std::string src_;
  size_t pos_ = 0;
  int line_ = 1, tok_line_ = 1;
  bool pending_brace_ = false;
};

// Strict number parse: the whole token must be a finite number.
bool parse_number(std::string_view t, double& v) {
  if (!t.empty() && t[0] == '+') t.remove_prefix(1);
  if (t.empty()) return false;
  auto [p, ec] = std::from_chars(t.data(), t.data() + t.size(), v);
  return ec == std::errc() && p == t.data() + t.size() && std::isfinite(v);
}

std::string shown(std::string_view t) { return t.empty() ? std::string("end of file") : "'" + std::string(t) + "'"; }

double expect_number(Lexer& lx, const char* what) {
  auto t = lx.next();
  double v;
  if (!parse_number(t, v)) lx.error(lx.tok_line(), std::string("expected a number for ") + what + ", got " + shown(t));
  return v;
}

void expect(Lexer& lx, std::string_view want, const char* context) {
  auto t = lx.next();
  if (t != want) lx.error(lx.tok_line(), "expected '" + std::string(want) + "' " + context + ", got " + shown(t));
}

bool parse_channel(std::string_view t, BvhChannel& c) {
  static const char* const names[] = {"Xposition", "Yposition", "Zposition", "Xrotation", "Yrotation", "Zrotation"};
  for (int i = 0; i < 6; ++i) {
    std::string_view n = names[i];
    if (t.size() == n.size()) {
      bool eq = true;
      for (size_t k = 0; k < t.size() && eq; ++k)
        eq = std::tolower((unsigned char)t[k]) == std::tolower((unsigned char)n[k]);
      if (eq) {
        c = BvhChannel(i);
        return true;
      }
    }
  }
  return false;
}

// Parses the body "{ OFFSET .. CHANNELS .. children }" of a ROOT/JOINT, or "{ OFFSET .. }" of an End Site.
void parse_node_body(Lexer& lx, Bvh& b, int idx, int depth) {
  if (depth > 512) lx.error(lx.line(), "hierarchy nested deeper than 512 levels");
  expect(lx, "{", ("after the name of '" + b.nodes[idx].name + "'").c_str());
  auto t = lx.next();
  if (t != "OFFSET") lx.error(lx.tok_line(), "expected OFFSET in '" + b.nodes[idx].name + "', got " + shown(t));
  for (int k = 0; k < 3; ++k) b.nodes[idx].offset[k] = expect_number(lx, "OFFSET");
  if (!b.nodes[idx].end_site) {
    t = lx.next();
    if (t != "CHANNELS")
      lx.error(lx.tok_line(), "expected CHANNELS in joint '" + b.nodes[idx].name + "', got " + shown(t));
    auto nt = lx.next();
    int line = lx.tok_line();
    double n;
    if (!parse_number(nt, n) || n != std::floor(n) || n < 0 || n > 6)
      lx.error(line, "CHANNELS count of '" + b.nodes[idx].name + "' must be an integer 0..6, got " + shown(nt));
    int seen = 0;
    for (int k = 0; k < int(n); ++k) {
      auto ct = lx.next();
      BvhChannel c;
      if (!parse_channel(ct, c))
        lx.error(lx.tok_line(), "joint '" + b.nodes[idx].name + "' declares CHANNELS " + std::to_string(int(n)) +
                                    " but token " + std::to_string(k + 1) + " is " + shown(ct) +
                                    ", not a channel name (Xposition .. Zrotation)");
      if (seen & (1 << int(c)))
        lx.error(lx.tok_line(), "channel " + std::string(ct) + " repeated in joint '" + b.nodes[idx].name + "'");
      seen |= 1 << int(c);
      b.nodes[idx].channels.push_back(c);
    }
  }
  for (;;) {
    t = lx.next();
    int line = lx.tok_line();
    if (t == "}") return;
    if (t == "JOINT" || t == "End") {
      if (b.nodes[idx].end_site) lx.error(line, "an End Site cannot have children");
      BvhNode child;
      child.parent = idx;
      child.line = line;
      if (t == "End") {
        auto s = lx.next();
        if (s != "Site") lx.error(lx.tok_line(), "expected 'Site' after 'End', got " + shown(s));
        child.end_site = true;
        child.name = b.nodes[idx].name + "_EndSite";
      } else {
        child.name = lx.rest_of_line();
        if (child.name.empty()) lx.error(line, "JOINT without a name");
      }
      b.nodes.push_back(std::move(child));
      parse_node_body(lx, b, int(b.nodes.size()) - 1, depth + 1);
      continue;
    }
    if (t.empty()) lx.error(line, "unexpected end of file inside '" + b.nodes[idx].name + "' (missing '}')");
    if (t == "MOTION" || t == "ROOT")
      lx.error(line, "found " + std::string(t) + " inside '" + b.nodes[idx].name + "' (missing '}')");
    lx.error(line, "expected JOINT, End Site or '}' in '" + b.nodes[idx].name + "', got " + shown(t));
  }
}

}  // namespace

Bvh parse_bvh(std::string_view text, const std::string& source) {
  Lexer lx(text, source);
  Bvh b;
  auto t = lx.next();
  if (t != "HIERARCHY") lx.error(lx.tok_line(), "expected HIERARCHY at the start, got " + shown(t));
  t = lx.next();
  if (t != "ROOT") lx.error(lx.tok_line(), "expected ROOT after HIERARCHY, got " + shown(t));
  BvhNode root;
  root.line = lx.tok_line();
  root.name = lx.rest_of_line();
  if (root.name.empty()) lx.error(root.line, "ROOT without a name");
  b.nodes.push_back(root);
  parse_node_body(lx, b, 0, 0);
  b.layout_channels();

  t = lx.next();
  if (t == "ROOT") lx.error(lx.tok_line(), "a second ROOT is not supported (one skeleton per file)");
  if (t != "MOTION") lx.error(lx.tok_line(), "expected MOTION after the hierarchy, got " + shown(t));
  t = lx.next();
  int frames_line = lx.tok_line();
  long declared = -1;
  {
    // "Frames:" then the count; also tolerate "Frames:759".
    std::string_view num;
    if (t == "Frames:")
      num = lx.next();
    else if (t.size() > 7 && t.substr(0, 7) == "Frames:")
      num = t.substr(7);
    else
      lx.error(frames_line, "expected 'Frames:' after MOTION, got " + shown(t));
    double v;
    if (!parse_number(num, v) || v < 0 || v != std::floor(v) || v > 1e9)
      lx.error(lx.tok_line(), "expected a non-negative integer frame count after 'Frames:', got " + shown(num));
    declared = long(v);
  }
  t = lx.next();
  if (t != "Frame") lx.error(lx.tok_line(), "expected 'Frame Time:' after the frame count, got " + shown(t));
  t = lx.next();
  if (t != "Time:") lx.error(lx.tok_line(), "expected 'Frame Time:', got 'Frame " + std::string(t) + "'");
  b.frame_time = expect_number(lx, "Frame Time");
  if (!(b.frame_time > 0)) lx.error(lx.tok_line(), "Frame Time must be positive, got " + std::to_string(b.frame_time));
  // fps() rounds 1 / Frame Time to an int: outside 1..10000 fps it would wrap or round to 0.
  if (b.frame_time < 1e-4 || b.frame_time > 1.0) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.9g", b.frame_time);
    lx.error(lx.tok_line(), std::string("Frame Time ") + buf + " s is outside 0.0001 .. 1 s (1 to 10000 fps)");
  }
  lx.skip_to_line_end();

  const int nc = b.num_channels;
  // Each value takes at least two bytes ("0 "), so the text bounds the reservation, not the header's claim.
  b.motion.reserve(std::min(size_t(std::max<long>(declared, 0)) * size_t(nc), text.size() / 2 + 1));
  int frames = 0;
  while (!lx.at_end()) {
    int line = lx.line();
    std::string_view l = lx.line_rest_raw();
    size_t p = 0;
    int count = 0;
    auto ws = [](char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\f' || c == '\v'; };
    while (p < l.size()) {
      while (p < l.size() && ws(l[p])) ++p;
      if (p >= l.size()) break;
      size_t e = p;
      while (e < l.size() && !ws(l[e])) ++e;
      double v;
      if (!parse_number(l.substr(p, e - p), v))
        lx.error(line, "frame " + std::to_string(frames + 1) + ": value " + std::to_string(count + 1) + " is '" +
                           std::string(l.substr(p, e - p)) + "', not a finite number");
      if (count >= nc)
        lx.error(line, "frame " + std::to_string(frames + 1) + " has more than the " + std::to_string(nc) +
                           " values the hierarchy declares");
      b.motion.push_back(v);
      ++count;
      p = e;
    }
    if (count == 0) continue;  // blank line (e.g. trailing newline)
    if (count != nc)
      lx.error(line, "frame " + std::to_string(frames + 1) + " has " + std::to_string(count) +
                         " values, the hierarchy declares " + std::to_string(nc) + " (truncated line?)");
    ++frames;
  }
  b.num_frames = frames;
  if (frames == 0) lx.error(frames_line, "no motion frames (Frames: " + std::to_string(declared) + ")");
  if (frames != declared) {
    std::string w = source + ":" + std::to_string(frames_line) + ": Frames: says " + std::to_string(declared) +
                    " but " + std::to_string(frames) + " frame lines follow; using " + std::to_string(frames);
    b.warnings.push_back(w);
    std::fprintf(stderr, "warning: %s\n", w.c_str());
  }
  return b;
}

Bvh read_bvh(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  GXL_CHECK(f, path, ": cannot open BVH file");
  std::ostringstream ss;
  ss << f.rdbuf();
  GXL_CHECK(!f.bad(), path, ": read error");
  return parse_bvh(ss.str(), path);
}

// ---------------------------------------------------------------------------------------------

Bvh convert_layout(const Bvh& in, BvhLayout layout) {
  if (layout == BvhLayout::Original) return in;
  Bvh out = in;
  out.warnings.clear();
  for (size_t n = 0; n < out.nodes.size(); ++n) {
    BvhNode& nd = out.nodes[n];
    if (nd.end_site) continue;
    EulerOrder o = in.nodes[n].rotation_order();
    nd.channels.clear();
    if (nd.parent < 0)
      for (int a = 0; a < 3; ++a) nd.channels.push_back(BvhChannel(a));
    else
      nd.offset = in.local_translation(int(n), 0);
    for (int a = 0; a < 3; ++a) nd.channels.push_back(BvhChannel(3 + o.axis[a]));
  }
  out.layout_channels();
  out.motion.assign(size_t(out.num_frames) * out.num_channels, 0.0);
  for (int t = 0; t < in.num_frames; ++t) {
    double* f = out.frame(t);
    for (size_t n = 0; n < out.nodes.size(); ++n) {
      const BvhNode& nd = out.nodes[n];
      if (nd.end_site) continue;
      int c = nd.first_channel;
      if (nd.parent < 0) {
        Vec3 p = in.local_translation(int(n), t);
        for (int a = 0; a < 3; ++a) f[c++] = p[a];
      }
      // Absent rotation channels read as 0 and rotation_order() keeps present ones first, so
      // the angle triple is already in the output channel order.
      Vec3 e = in.euler(int(n), t);
      for (int a = 0; a < 3; ++a) f[c++] = e[a];
    }
  }
  return out;
}

namespace {
void format_number(std::string& s, double v) {
  // %.6f of the largest double is 309 digits + sign + point + 6 decimals: 317 characters.
  char buf[340];
  if (std::fabs(v) < 5e-7) v = 0.0;  // avoid "-0.000000"
  const int n = std::snprintf(buf, sizeof buf, "%.6f", v);
  GXL_CHECK(n > 0 && size_t(n) < sizeof buf, "format_bvh: cannot format the value ", v);
  s.append(buf, size_t(n));
}

void format_node(std::string& s, const Bvh& b, const std::vector<std::vector<int>>& children, int idx, int depth) {
  const BvhNode& nd = b.nodes[idx];
  std::string ind(size_t(depth), '\t');
  if (nd.parent < 0)
    s += "ROOT " + nd.name + "\n";
  else if (nd.end_site)
    s += ind + "End Site\n";
  else
    s += ind + "JOINT " + nd.name + "\n";
  s += ind + "{\n" + ind + "\tOFFSET";
  for (double v : nd.offset) {
    s += ' ';
    format_number(s, v);
  }
  s += "\n";
  if (!nd.end_site) {
    s += ind + "\tCHANNELS " + std::to_string(nd.channels.size());
    for (auto c : nd.channels) {
      s += ' ';
      s += channel_name(c);
    }
    s += "\n";
  }
  for (int c : children[idx]) format_node(s, b, children, c, depth + 1);
  s += ind + "}\n";
}
}  // namespace

std::string format_bvh(const Bvh& b) {
  GXL_CHECK(!b.nodes.empty() && b.nodes[0].parent < 0, "format_bvh: node 0 must be the root");
  GXL_CHECK(b.motion.size() == size_t(b.num_frames) * b.num_channels, "format_bvh: motion holds ", b.motion.size(),
            " values, expected ", b.num_frames, " frames x ", b.num_channels, " channels");
  for (size_t n = 0; n < b.nodes.size(); ++n)
    for (double v : b.nodes[n].offset)
      GXL_CHECK(std::isfinite(v), "format_bvh: OFFSET of '", b.nodes[n].name, "' is not finite");
  for (size_t k = 0; k < b.motion.size(); ++k)  // the reader refuses nan, so the writer never writes one
    GXL_CHECK(std::isfinite(b.motion[k]), "format_bvh: frame ", k / size_t(std::max(b.num_channels, 1)) + 1, ", value ",
              k % size_t(std::max(b.num_channels, 1)) + 1, " is not a finite number");
  std::string s = "HIERARCHY\n";
  s.reserve(size_t(b.num_frames) * b.num_channels * 11 + 4096);
  // Children lists up front: scanning every node for each parent made writing quadratic in the joints.
  std::vector<std::vector<int>> children(b.nodes.size());
  for (int c = 1; c < int(b.nodes.size()); ++c) {
    const int p = b.nodes[c].parent;
    GXL_CHECK(p >= 0 && p < c, "format_bvh: node ", c, " has parent ", p, ", expected an earlier node");
    children[size_t(p)].push_back(c);
  }
  format_node(s, b, children, 0, 0);
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.9g", b.frame_time);
  s += "MOTION\nFrames: " + std::to_string(b.num_frames) + "\nFrame Time: " + buf + "\n";
  for (int t = 0; t < b.num_frames; ++t) {
    const double* f = b.frame(t);
    for (int c = 0; c < b.num_channels; ++c) {
      if (c) s += ' ';
      format_number(s, f[c]);
    }
    s += '\n';
  }
  return s;
}

void check_not_same_file(const std::string& out, const std::string& in) {
  namespace fs = std::filesystem;
  std::error_code ec;
  bool same = fs::exists(out, ec) && fs::exists(in, ec) && fs::equivalent(out, in, ec);
  if (!same) same = fs::weakly_canonical(out, ec) == fs::weakly_canonical(in, ec);
  GXL_CHECK(!same, out, ": refusing to overwrite the input file ", in);
}

void write_bvh(const std::string& path, const Bvh& bvh, BvhLayout layout, const std::vector<std::string>& protect) {
  for (const auto& p : protect) check_not_same_file(path, p);
  std::string text;
  try {
    text = format_bvh(layout == BvhLayout::Original ? bvh : convert_layout(bvh, layout));
  } catch (const Error& e) {
    fail(path, ": ", e.what());
  }
  write_file_atomic(path, text, "write_bvh");
}

}  // namespace gxl
