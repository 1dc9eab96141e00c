// Every gesturexl subcommand is one function in its own apps/cmd_<name>.cpp, listed in main.cpp.
// argv[0] is "gesturexl", argv[1] the subcommand; flags start at argv[2]. Returns the exit code.
#pragma once

namespace gxl::app {
int cmd_bvh(int argc, char** argv);           // apps/cmd_bvh.cpp
int cmd_prepare(int argc, char** argv);       // apps/cmd_prepare.cpp
int cmd_features(int argc, char** argv);      // apps/cmd_features.cpp
int cmd_train(int argc, char** argv);         // apps/cmd_train.cpp
int cmd_generate(int argc, char** argv);      // apps/cmd_generate.cpp
int cmd_gradcheck(int argc, char** argv);     // apps/cmd_gradcheck.cpp
int cmd_info(int argc, char** argv);          // apps/cmd_info.cpp
int cmd_demo(int argc, char** argv);          // apps/cmd_demo.cpp
int cmd_evaluate(int argc, char** argv);      // apps/cmd_evaluate.cpp
int cmd_fgd_train(int argc, char** argv);     // apps/cmd_fgd_train.cpp
int cmd_import_torch(int argc, char** argv);  // apps/cmd_import_torch.cpp
int cmd_view(int argc, char** argv);          // apps/cmd_view.cpp
int cmd_render(int argc, char** argv);        // apps/cmd_render.cpp
}  // namespace gxl::app
