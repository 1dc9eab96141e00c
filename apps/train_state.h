// Training state: where a run is, saved as the checkpoint metadata gesturexl.train_state and read back by
// --resume. One field list (TrainState::fields) serves both directions, so save and resume cannot drift.
// Contract:
// - The state is "about to run step step_in_epoch of epoch `epoch`"; global_step counts the optimizer steps
//   done. dropout_counter is the dropout stream's position; seed, lanes and lr are what the run was made with.
// - best_val is +Inf until a validation loss is known; JSON has no Inf, so it is written as null, and null
//   reads back as +Inf.
// - memory names the lane-memory sidecar in the run folder ("" when every lane's memory is empty, as at an
//   epoch start); it may be absent. Every other field is required: a missing or mistyped one is a gxl::Error
//   naming the field and `where`.
#pragma once
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace gxl::app {

struct TrainState {
  int64_t epoch = 0, step_in_epoch = 0, global_step = 0;
  double best_val = INFINITY;  // lowest validation loss so far
  uint64_t dropout_counter = 0;
  uint64_t seed = 0;
  int64_t lanes = 0;
  double lr = 0;
  std::vector<double> epoch_train_loss;  // mean training loss of every finished epoch
  double epoch_loss_sum = 0;             // running sum of this epoch's step losses
  int64_t epoch_loss_n = 0;
  std::string memory;

  // The layout: f(key, field, required) for every field.
  template <class Self, class F>
  static void fields(Self& s, F&& f) {
    f("epoch", s.epoch, true);
    f("step_in_epoch", s.step_in_epoch, true);
    f("global_step", s.global_step, true);
    f("best_val", s.best_val, true);
    f("dropout_counter", s.dropout_counter, true);
    f("seed", s.seed, true);
    f("lanes", s.lanes, true);
    f("lr", s.lr, true);
    f("epoch_train_loss", s.epoch_train_loss, true);
    f("epoch_loss_sum", s.epoch_loss_sum, true);
    f("epoch_loss_n", s.epoch_loss_n, true);
    f("memory", s.memory, false);
  }
};

nlohmann::json train_state_to_json(const TrainState& s);
TrainState train_state_from_json(const nlohmann::json& j, const std::string& where);

}  // namespace gxl::app
