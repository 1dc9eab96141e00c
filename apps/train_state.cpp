#include "apps/train_state.h"

#include <type_traits>

#include "core/error.h"

namespace gxl::app {

nlohmann::json train_state_to_json(const TrainState& s) {
  nlohmann::json j = nlohmann::json::object();
  TrainState::fields(s, [&](const char* key, const auto& v, bool) {
    if constexpr (std::is_same_v<std::decay_t<decltype(v)>, double>)
      j[key] = std::isfinite(v) ? nlohmann::json(v) : nlohmann::json();
    else
      j[key] = v;
  });
  return j;
}

TrainState train_state_from_json(const nlohmann::json& j, const std::string& where) {
  GXL_CHECK(j.is_object(), where, ": gesturexl.train_state is not a JSON object");
  TrainState s;
  TrainState::fields(s, [&](const char* key, auto& v, bool required) {
    if (!j.contains(key)) {
      GXL_CHECK(!required, where, ": gesturexl.train_state has no '", key, "'");
      return;
    }
    const nlohmann::json& x = j[key];
    try {
      if constexpr (std::is_same_v<std::decay_t<decltype(v)>, double>)
        v = x.is_null() ? INFINITY : x.get<double>();
      else
        x.get_to(v);
    } catch (const nlohmann::json::exception& e) {
      fail(where, ": gesturexl.train_state '", key, "' = ", x.dump(), ": ", e.what());
    }
  });
  return s;
}

}  // namespace gxl::app
