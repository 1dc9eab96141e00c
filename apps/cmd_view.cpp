// gesturexl view: one self-contained HTML page that plays BVH motion, speech and captions (apps/viewer_page.h).
#include <cstdio>
#include <filesystem>
#include <string>

#include "apps/args.h"
#include "apps/commands.h"
#include "apps/viewer_page.h"
#include "core/error.h"

namespace gxl::app {

int cmd_view(int argc, char** argv) {
  Args a("view",
         {{"--interlocutor", true, "the interlocutor's BVH: stands opposite the main agent, facing it"},
          {"--compare", true, "another BVH beside the main agent (repeatable), e.g. natural against generated"},
          {"--audio", true, "the main agent's speech (any libsndfile format)"},
          {"--inter-audio", true, "the interlocutor's speech"},
          {"--transcript", true, "the main agent's words (.tsv or .TextGrid): captions and speech indicator"},
          {"--inter-transcript", true, "the interlocutor's words"},
          {"--title", true, "page title (default: the main BVH's file name)"},
          {"--out", true, "output .html"}},
         argc, argv, 2);
  if (a.help() || argc <= 2) {
    std::printf(
        "%s",
        a.usage("MAIN.bvh [--interlocutor B.bvh] [--compare C.bvh ...] [--audio MAIN.wav] [--inter-audio B.wav]\n"
                "                 [--transcript MAIN.tsv|.TextGrid] [--inter-transcript ...] --out page.html",
                "  gesturexl view motion.bvh --audio speech.wav --transcript speech.tsv --out motion.html\n"
                "  gesturexl view main.bvh --interlocutor inter.bvh --audio main.wav --inter-audio inter.wav --out "
                "dyad.html\n"
                "  gesturexl view generated.bvh --compare natural.bvh --out compare.html\n"
                "\nOpen the page from disk in a browser (no server, no network). page.html#t=12.5 opens paused at\n"
                "12.5 s. Space plays and pauses; drag to orbit, scroll to zoom.")
            .c_str());
    return a.help() ? 0 : 2;
  }
  GXL_CHECK(a.positional().size() == 1, "view: expected exactly one MAIN.bvh, got ", a.positional().size(),
            " positional arguments");
  namespace fs = std::filesystem;
  auto stem = [](const std::string& p) { return fs::path(p).stem().string(); };
  auto need = [](const std::string& p, const char* flag) {
    GXL_CHECK(fs::is_regular_file(p), "view: ", flag, " file '", p, "' not found");
  };
  ViewerInputs in;
  const std::string main = a.positional()[0];
  need(main, "MAIN.bvh");
  in.figures.push_back({main, stem(main), FigureRole::Main});
  if (a.has("--interlocutor")) {
    need(a.str("--interlocutor"), "--interlocutor");
    in.figures.push_back({a.str("--interlocutor"), stem(a.str("--interlocutor")), FigureRole::Interlocutor});
  }
  for (const auto& c : a.all("--compare")) {
    need(c, "--compare");
    in.figures.push_back({c, stem(c), FigureRole::Compare});
  }
  in.main_speech = {"main agent", a.str("--audio", ""), a.str("--transcript", "")};
  in.inter_speech = {"interlocutor", a.str("--inter-audio", ""), a.str("--inter-transcript", "")};
  for (const char* f : {"--audio", "--transcript", "--inter-audio", "--inter-transcript"})
    if (a.has(f)) need(a.str(f), f);
  if (!a.has("--inter-audio") && !a.has("--inter-transcript") && !a.has("--interlocutor")) in.inter_speech.name = "";
  in.title = a.str("--title", fs::path(main).filename().string());
  const std::string out = a.str("--out");
  write_viewer_page(in, out);
  std::printf("wrote %s (%.1f MB): open it in a browser\n", out.c_str(), double(fs::file_size(out)) / 1e6);
  return 0;
}

}  // namespace gxl::app
