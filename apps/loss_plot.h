// The loss curve of a run as a PNG, from its metrics.jsonl: training loss per step (blue line) and validation
// loss per epoch (red dots, at the step it was measured), with axes, ticks, axis titles (step, L_c) and a
// legend; the y axis is logarithmic when the losses span more than two decades (apps/plot.h, Cairo).
#pragma once
#include <string>

namespace gxl::app {

void write_loss_plot(const std::string& metrics_jsonl, const std::string& png_path);

}  // namespace gxl::app
