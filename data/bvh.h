// BVH motion files: reader and writer (docs/specs.md §3).
// Contract:
// - Reader accepts the full grammar: one ROOT, nested JOINT / End Site blocks, OFFSET, CHANNELS with
//   any count (0..6) and order, position channels on any joint. Tokens are split on any whitespace
//   (CRLF files work); numbers may be 1e-05, -0, .5, +1. Names are the rest of the line, trimmed.
// - Every malformed input is a gxl::Error naming the file, the line and what was expected.
//   A truncated or garbled motion line is an error; a `Frames:` count that disagrees with the lines
//   present is a warning (Bvh::warnings and stderr) and the lines present are used.
// - Position channels of any joint (root included) are its full local translation; they replace
//   OFFSET rather than adding to it (docs/model-spec.md §7).
// - Frame Time must lie in 0.0001 .. 1 s (1 to 10000 fps); the header's frame count never sizes an
//   allocation beyond what the text can hold.
// - Writer: atomic (core/atomic_file.h), refuses to overwrite `protect` paths, standard
//   HIERARCHY/MOTION layout with tab indentation; values with 6 decimals.
#pragma once
#include <array>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "data/rotation.h"

namespace gxl {

enum class BvhChannel : uint8_t { Xposition, Yposition, Zposition, Xrotation, Yrotation, Zrotation };
const char* channel_name(BvhChannel c);
inline bool is_position(BvhChannel c) { return c <= BvhChannel::Zposition; }
inline int channel_axis(BvhChannel c) { return int(c) % 3; }

struct BvhNode {
  std::string name;  // End Sites get "<parent>_EndSite" (BVH gives them no name)
  int parent = -1;   // index into Bvh::nodes; -1 for the root
  bool end_site = false;
  Vec3 offset{0, 0, 0};
  std::vector<BvhChannel> channels;  // file order; empty for End Sites
  int first_channel = 0;             // column of channels[0] within a motion frame
  int line = 0;                      // line of the ROOT/JOINT/End keyword, for messages

  bool has_position() const;
  int rotation_count() const;
  // Euler order of the rotation channels; absent axes are appended (their angle is 0, so the
  // matrix is the product of the present rotations in file order).
  EulerOrder rotation_order() const;
};

struct Bvh {
  std::vector<BvhNode> nodes;  // depth-first file order: joints and End Sites
  double frame_time = 1.0 / 30.0;
  int num_frames = 0;
  int num_channels = 0;        // values per frame
  std::vector<double> motion;  // [num_frames, num_channels], row-major
  std::vector<std::string> warnings;

  const double* frame(int t) const { return motion.data() + size_t(t) * num_channels; }
  double* frame(int t) { return motion.data() + size_t(t) * num_channels; }
  std::vector<int> joint_nodes() const;  // node indices of joints (End Sites excluded), file order
  int num_joints() const;
  int fps() const;  // round(1 / frame_time)

  // Local translation of node n in frame t: position channels where present (the missing axes
  // from OFFSET), else OFFSET.
  Vec3 local_translation(int n, int t) const;
  // Euler angles of node n in frame t in rotation_order() (absent axes 0).
  Vec3 euler(int n, int t) const;
  Mat3 local_rotation(int n, int t) const;

  // Recomputes first_channel and num_channels from the channel lists.
  void layout_channels();
};

Bvh parse_bvh(std::string_view text, const std::string& source = "<bvh>");
Bvh read_bvh(const std::string& path);

enum class BvhLayout {
  Original,     // the input's own channels
  RootPosRot3,  // root: 3 position + 3 rotation; other joints: 3 rotation, each in its own Euler order
};

// Same motion in another channel layout. For RootPosRot3 a non-root joint's OFFSET becomes its
// frame-0 local translation, so joints with constant position channels keep their pose exactly.
Bvh convert_layout(const Bvh& in, BvhLayout layout);

std::string format_bvh(const Bvh& bvh);
// Writes atomically. Throws if `path` equals (same file as) any path in `protect`.
void write_bvh(const std::string& path, const Bvh& bvh, BvhLayout layout = BvhLayout::Original,
               const std::vector<std::string>& protect = {});

// Throws gxl::Error if `out` names the same file as `in` (outputs never overwrite inputs).
void check_not_same_file(const std::string& out, const std::string& in);

}  // namespace gxl
