#include "apps/loss_plot.h"

#include <fstream>
#include <string>

#include <nlohmann/json.hpp>

#include "apps/plot.h"
#include "core/error.h"

namespace gxl::app {

void write_loss_plot(const std::string& metrics_jsonl, const std::string& png_path) {
  std::ifstream in(metrics_jsonl);
  GXL_CHECK(in.good(), "loss plot: cannot read ", metrics_jsonl);
  Series tr{"training (per step)", {}, {}, {0.16, 0.35, 0.78}, true, false};
  Series va{"validation (per epoch)", {}, {}, {0.82, 0.16, 0.16}, true, true};
  std::string line;
  int n = 0;
  while (std::getline(in, line)) {
    ++n;
    if (line.empty()) continue;
    nlohmann::json j;
    try {
      j = nlohmann::json::parse(line);
    } catch (const std::exception& e) {
      fail("loss plot: ", metrics_jsonl, ":", n, ": ", e.what());
    }
    if (j["type"] == "train") {
      tr.x.push_back(j["step"].get<double>());
      tr.y.push_back(j["loss"].get<double>());
    }
    if (j["type"] == "val" && j["val_loss"].is_number()) {
      va.x.push_back(j["step"].get<double>());
      va.y.push_back(j["val_loss"].get<double>());
    }
  }
  GXL_CHECK(!tr.x.empty(), "loss plot: no training steps in ", metrics_jsonl);
  LinePlot p;
  p.title = "training loss";
  p.x_title = "step";
  p.y_title = "L_c";
  p.series.push_back(tr);
  if (!va.x.empty()) p.series.push_back(va);
  write_line_plot(p, png_path);
}

}  // namespace gxl::app
