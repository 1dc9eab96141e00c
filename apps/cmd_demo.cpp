// gesturexl demo: the README's main job. From a fresh clone: prepare the bundled tiny GENEA-layout dataset,
// train a small model on it for a few minutes on CPU, generate a BVH for its validation session, and say
// where everything is.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "apps/args.h"
#include "apps/commands.h"
#include "apps/trainer.h"
#include "apps/viewer_page.h"
#include "core/error.h"

namespace fs = std::filesystem;

namespace gxl::app {

int cmd_demo(int argc, char** argv) {
  Args a("demo",
         {{"--out", true, "run directory (default runs/demo)"},
          {"--steps", true, "training steps (default 400)"},
          {"--root", true, "repository root holding testdata/ and configs/ (default: the source tree)"}},
         argc, argv, 2);
  if (a.help()) {
    std::printf(
        "%s",
        a.usage("[--out DIR] [--steps N]", "  gesturexl demo\n  gesturexl demo --steps 100 --out /tmp/demo").c_str());
    return 0;
  }
  const fs::path root = a.str("--root", GXL_SOURCE_DIR);
  const fs::path data = root / "testdata" / "genea_tiny";
  const fs::path vectors = root / "testdata" / "wordvec" / "gensim" / "lee_fasttext_new.bin";
  const fs::path config = root / "configs" / "small.json";
  for (const auto& p : {data, vectors, config})
    GXL_CHECK(fs::exists(p), "demo: missing ", p.string(), " (run from a GestureXL checkout or pass --root)");
  const fs::path out = a.str("--out", "runs/demo");
  const int64_t steps = a.integer("--steps", 400);
  GXL_CHECK(steps > 0, "demo: --steps must be positive");
  const auto t0 = std::chrono::steady_clock::now();

  std::printf("GestureXL demo: training %s on %s for %lld steps\n", config.string().c_str(), data.string().c_str(),
              (long long)steps);
  TrainOptions o;
  o.data = data.string();
  o.vectors = vectors.string();
  o.config = config.string();
  o.out = out.string();
  o.steps = steps;
  o.lanes = 3;  // the tiny dataset has three training sessions
  o.lr = 3e-4;  // far above the paper's 1e-5: a few CPU minutes instead of days
  o.seed = 1;
  TrainCallbacks cb;
  cb.log = [](const std::string& s) { std::printf("%s\n", s.c_str()); };
  int64_t last_print = 0;
  cb.step = [&](const StepInfo& s) {
    if (s.step == 1 || s.step - last_print >= 25 || s.step == steps) {
      std::printf("step %4lld/%lld  loss %.4f  (rot %.4f pos %.3f vel %.3f acc %.3f kin %.3f)  %.0f frames/s\n",
                  (long long)s.step, (long long)steps, s.total, s.rot, s.pos, s.vel, s.acc, s.kin, s.frames_per_s);
      std::fflush(stdout);
      last_print = s.step;
    }
  };
  TrainResult r = train(o, cb);
  const double train_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  const fs::path bvh = out / "val_2023_v0_001_generated.bvh";
  const std::string ckpt = fs::exists(r.best_ckpt) ? r.best_ckpt : r.last_ckpt;
  const std::string val = (data / "val").string();
  const std::string mw = val + "/main-agent/wav/val_2023_v0_001_main-agent.wav",
                    mt = val + "/main-agent/tsv/val_2023_v0_001_main-agent.tsv",
                    iw = val + "/interloctr/wav/val_2023_v0_001_interloctr.wav",
                    it = val + "/interloctr/tsv/val_2023_v0_001_interloctr.tsv";
  std::vector<std::string> gargs = {
      "gesturexl",          "generate", "--checkpoint",    ckpt, "--main-wav",  mw,
      "--main-transcript",  mt,         "--main-speaker",  "01", "--inter-wav", iw,
      "--inter-transcript", it,         "--inter-speaker", "02", "--out",       bvh.string()};
  std::vector<char*> gv;
  for (auto& s : gargs) gv.push_back(s.data());
  const int rc = cmd_generate(int(gv.size()), gv.data());
  GXL_CHECK(rc == 0, "demo: generation failed");
  // The generated motion beside the captured motion of the same session, with both speakers' speech.
  const fs::path page = out / "demo.html";
  std::string page_note;
  try {
    ViewerInputs v;
    v.figures.push_back({bvh.string(), "generated", FigureRole::Main});
    const std::string natural = val + "/main-agent/bvh/val_2023_v0_001_main-agent.bvh";
    if (fs::exists(natural)) v.figures.push_back({natural, "natural (motion capture)", FigureRole::Compare});
    v.main_speech = {"main agent", mw, mt};
    v.inter_speech = {"interlocutor", iw, it};
    v.title = "GestureXL demo";
    write_viewer_page(v, page.string());
  } catch (const Error& e) {
    page_note = e.what();
  }
  const double total_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  std::printf("\nGestureXL demo done in %.0f s (training %.0f s)\n", total_s, train_s);
  std::printf("  training loss, mean of the first epoch: %.4f -> last epoch: %.4f\n", r.first_loss, r.last_loss);
  if (std::isfinite(r.best_val)) std::printf("  best validation loss: %.4f\n", r.best_val);
  std::printf("  checkpoint:     %s\n  generated BVH:  %s\n  loss plot:      %s\n  metrics:        %s\n", ckpt.c_str(),
              bvh.string().c_str(), r.plot.c_str(), r.metrics.c_str());
  if (page_note.empty())
    std::printf("  viewer:         %s   <- open it in a browser to watch the motion\n", page.string().c_str());
  else
    std::printf("  viewer:         not written (%s)\n", page_note.c_str());
  return 0;
}

}  // namespace gxl::app
