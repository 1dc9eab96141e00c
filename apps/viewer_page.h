// The self-contained HTML viewer (`gesturexl view`, `generate --view`, `demo`): one file that plays BVH motion
// with three.js from file://, with no server and no network.
// Contract:
// - The page inlines the three.js modules (three.core.js, three.module.js, BVHLoader, OrbitControls) from
//   viewer/node_modules/three, the page script viewer/page.js, every BVH, each speaker's audio (16 kHz mono
//   16-bit WAV, base64) and transcript words. Nothing is fetched at run time.
// - Embedded BVH are rewritten for three.js's BVHLoader, which adds position channels to OFFSET: an axis with a
//   position channel gets OFFSET 0 there, so the loaded bone translation is the channel value, as in data/bvh.h
//   (channels replace OFFSET). The page's joint positions then equal fk_bvh_frame.
// - Layout: the main agent and its --compare figures stand side by side facing +Z; an interlocutor stands
//   opposite, facing them. Each figure is centred on its frame-0 root and turned by its frame-0 heading
//   (left-minus-right joints), a rigid transform the page's jointPositions() undoes.
// - page.html#t=SECONDS opens paused at that time; window.gxl is the test hook (see viewer/page.js).
// - The file is written atomically (temp file in the same folder, then rename); inputs are never overwritten.
#pragma once
#include <string>
#include <vector>

#include "data/bvh.h"

namespace gxl::app {

enum class FigureRole { Main, Interlocutor, Compare };

struct ViewerFigure {
  std::string bvh;  // path
  std::string label;
  FigureRole role = FigureRole::Main;
};

struct ViewerSpeaker {  // the speech of the main agent or of the interlocutor (both optional)
  std::string name;
  std::string audio;       // path ("" = none)
  std::string transcript;  // .tsv or .TextGrid ("" = none)
};

struct ViewerInputs {
  std::vector<ViewerFigure> figures;  // exactly one Main; at most one Interlocutor
  ViewerSpeaker main_speech, inter_speech;
  std::string title = "GestureXL";
};

// viewer/ of the source tree, or $GXL_VIEWER_DIR; throws naming the missing file if three.js is not installed.
std::string viewer_dir();

// The BVH text that three.js's BVHLoader loads to the joint positions of data/bvh.h.
std::string bvh_for_three(const Bvh& b);

// Rigid placement of a figure: the page applies p' = R_y(yaw) (p - (cx, 0, cz)) + (x, 0, z).
struct Placement {
  double cx = 0, cz = 0, yaw = 0, x = 0, z = 0;
};
// Yaw (radians) that turns the frame-0 heading of `b` to +Z; 0 if it has no left/right joints.
double facing_yaw(const Bvh& b);

std::string viewer_html(const ViewerInputs& in, const std::string& viewer_dir);
// Builds the page and writes it atomically to `out`; refuses to overwrite any input.
void write_viewer_page(const ViewerInputs& in, const std::string& out);

}  // namespace gxl::app
