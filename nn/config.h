// ModelConfig: every size and rate of a GestureXL network. Loaded from and saved to JSON with exactly
// these keys; configs/paper.json holds the paper's Table 1 values.
#pragma once
#include <cstdint>
#include <string>

#include <nlohmann/json.hpp>

namespace gxl {

struct ModelConfig {
  int64_t d_model = 1024;   // d
  int64_t n_head = 32;      // H
  int64_t d_head = 32;      // Dh
  int64_t d_inner = 4096;   // feed-forward width
  int64_t n_self = 4;       // self-attention layers over the main agent
  int64_t n_cross = 2;      // cross-attention layers over the interlocutor
  double dropout = 0.2;     // embeddings, positions, residual branches, feed-forward, output
  double dropatt = 0.0;     // attention probabilities
  int64_t mem_len = 180;    // frames of memory per layer
  int64_t seg_len = 90;     // frames per segment (Q)
  int64_t speaker_dim = 8;  // Ds
  int64_t n_speakers = 17;
  int64_t audio_dim = 768;  // Da
  int64_t text_dim = 300;   // Dt
  int64_t pose_dim = 501;   // P = 3 + 6 J (+ K moving translation channels)
  // Motion target (data/motion_target.h): "paper" or "moving". Optional key; written only when "moving".
  std::string target = "paper";

  int64_t input_dim() const { return speaker_dim + audio_dim + text_dim; }
  int64_t hd() const { return n_head * d_head; }
  // Throws naming the key if a value is out of range (e.g. odd d_model, negative sizes), any size is 2^20 or
  // more, or the model would have more than 2^28 parameters (approx_params).
  void validate() const;
  double approx_params() const;  // parameter count to within the small terms (biases, norms)
  nlohmann::json to_json() const;
  // Every key but "target" is required; unknown keys and wrong types are errors naming the key and `source`.
  static ModelConfig from_json(const nlohmann::json& j, const std::string& source = "config");
  static ModelConfig load(const std::string& path);
};

}  // namespace gxl
