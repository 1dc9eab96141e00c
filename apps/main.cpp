// gesturexl: one binary, one subcommand per job. Add a command: write apps/cmd_<name>.cpp,
// declare it in apps/commands.h and list it below.
#include <cstdio>
#include <cstring>
#include <exception>
#include <string>

#include "apps/commands.h"
#include "core/error.h"

namespace {
struct Command {
  const char* name;
  int (*run)(int, char**);
  const char* summary;
};

const Command kCommands[] = {
    {"demo", gxl::app::cmd_demo, "train a small model on the bundled tiny dataset and generate a BVH (a few minutes)"},
    {"train", gxl::app::cmd_train, "train a model on a GENEA-layout dataset or a feature cache"},
    {"bvh", gxl::app::cmd_bvh, "inspect and convert BVH motion: info, positions, resample, roundtrip"},
    {"prepare", gxl::app::cmd_prepare, "extract audio/text features and motion targets of a dataset into a cache"},
    {"features", gxl::app::cmd_features, "audio or text features of one file as .npy"},
    {"generate", gxl::app::cmd_generate,
     "generate BVH motion from speech with a trained checkpoint (one file or a split)"},
    {"evaluate", gxl::app::cmd_evaluate,
     "objective metrics of generated against natural BVH: FGD, kinematics, beat consistency (GENEA 2023)"},
    {"fgd-train", gxl::app::cmd_fgd_train,
     "train the FGD feature extractor (the GENEA 2023 autoencoder) on any BVH set"},
    {"import-torch", gxl::app::cmd_import_torch, "convert a PyTorch checkpoint (torch.save) to safetensors"},
    {"info", gxl::app::cmd_info, "show a checkpoint's config, parameter count, training state and speakers"},
    {"view", gxl::app::cmd_view, "write a self-contained HTML page that plays BVH motion with speech and captions"},
    {"render", gxl::app::cmd_render, "render BVH motion to an MP4 video (with audio) and a contact sheet PNG"},
    {"gradcheck", gxl::app::cmd_gradcheck, "finite-difference check of the model's and the FK loss's gradients"},
};

void print_help() {
  std::printf(
      "gesturexl: Transformer-XL co-speech gesture generation on CPU\n\nusage: gesturexl COMMAND "
      "[flags]\n\ncommands:\n");
  for (const auto& c : kCommands) std::printf("  %-10s %s\n", c.name, c.summary);
  std::printf("\nRun 'gesturexl COMMAND --help' for the flags and examples of a command.\n");
}
}  // namespace

int main(int argc, char** argv) {
  if (argc < 2 || !std::strcmp(argv[1], "--help") || !std::strcmp(argv[1], "-h") || !std::strcmp(argv[1], "help")) {
    print_help();
    return argc < 2 ? 2 : 0;
  }
  for (const auto& c : kCommands) {
    if (std::string(argv[1]) == c.name) {
      try {
        return c.run(argc, argv);
      } catch (const std::exception& e) {
        std::fprintf(stderr, "gesturexl %s: error: %s\n", c.name, e.what());
        return 1;
      }
    }
  }
  std::fprintf(stderr, "gesturexl: unknown command '%s'\n\n", argv[1]);
  print_help();
  return 2;
}
