// The loss curve of a run as a PNG, from its metrics.jsonl: training loss per step (blue) and validation
// loss per epoch (red, at the step it was measured), on a shared log axis (grey line per decade). No external
// plotting tool: a small raster and a PNG encoder (stored deflate blocks, CRC-32, Adler-32).
#pragma once
#include <cstdint>
#include <string>
#include <vector>

namespace gxl::app {

// An 8-bit RGB raster [H, W, 3] as PNG bytes (the encoder the loss plot uses; also the evaluation histograms).
std::vector<uint8_t> encode_png_rgb(int width, int height, const std::vector<uint8_t>& rgb);

void write_loss_plot(const std::string& metrics_jsonl, const std::string& png_path);

}  // namespace gxl::app
