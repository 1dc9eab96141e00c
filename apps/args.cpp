#include "apps/args.h"

#include <cstdlib>
#include <sstream>

namespace gxl::app {

Args::Args(const std::string& command, const std::vector<FlagSpec>& spec, int argc, char** argv, int first)
    : command_(command), spec_(spec) {
  for (int i = first; i < argc; ++i) {
    std::string a = argv[i];
    if (a == "--help" || a == "-h") {
      help_ = true;
      continue;
    }
    if (a.size() > 2 && a.rfind("--", 0) == 0) {
      std::string name = a, value;
      bool inline_value = false;
      if (auto eq = a.find('='); eq != std::string::npos) {
        name = a.substr(0, eq);
        value = a.substr(eq + 1);
        inline_value = true;
      }
      const FlagSpec* f = nullptr;
      for (const auto& s : spec_)
        if (s.name == name) f = &s;
      GXL_CHECK(f, command_, ": unknown flag '", name, "' (see gesturexl ", command_, " --help)");
      if (f->takes_value) {
        if (!inline_value) {
          GXL_CHECK(i + 1 < argc, command_, ": flag ", name, " needs a value");
          value = argv[++i];
        }
      } else {
        GXL_CHECK(!inline_value, command_, ": flag ", name, " takes no value");
        value = "1";
      }
      values_[name] = value;
      all_[name].push_back(value);
    } else {
      positional_.push_back(a);
    }
  }
}

std::string Args::str(const std::string& flag) const {
  auto it = values_.find(flag);
  GXL_CHECK(it != values_.end(), command_, ": missing required flag ", flag);
  return it->second;
}

std::string Args::str(const std::string& flag, const std::string& dflt) const {
  auto it = values_.find(flag);
  return it == values_.end() ? dflt : it->second;
}

long long Args::integer(const std::string& flag, long long dflt) const {
  auto it = values_.find(flag);
  if (it == values_.end()) return dflt;
  char* end = nullptr;
  long long v = std::strtoll(it->second.c_str(), &end, 10);
  GXL_CHECK(!it->second.empty() && *end == '\0', command_, ": flag ", flag, " expects an integer, got '", it->second,
            "'");
  return v;
}

double Args::real(const std::string& flag, double dflt) const {
  auto it = values_.find(flag);
  if (it == values_.end()) return dflt;
  char* end = nullptr;
  double v = std::strtod(it->second.c_str(), &end);
  GXL_CHECK(!it->second.empty() && *end == '\0', command_, ": flag ", flag, " expects a number, got '", it->second,
            "'");
  return v;
}

std::vector<std::string> Args::all(const std::string& flag) const {
  auto it = all_.find(flag);
  return it == all_.end() ? std::vector<std::string>{} : it->second;
}

std::string Args::usage(const std::string& synopsis, const std::string& examples) const {
  std::ostringstream os;
  os << "usage: gesturexl " << command_ << " " << synopsis << "\n\nflags:\n";
  for (const auto& s : spec_)
    os << "  " << s.name << (s.takes_value ? " VALUE" : "")
       << std::string(s.name.size() < 22 ? 22 - s.name.size() : 1, ' ') << s.help << "\n";
  os << "\nexamples:\n" << examples << "\n";
  return os.str();
}

}  // namespace gxl::app
