// Command-line flags for gesturexl subcommands: declared up front, so an unknown flag, a missing
// value or a wrong type is an error that names the flag, before anything is read or written.
#pragma once
#include <map>
#include <string>
#include <vector>

#include "core/error.h"

namespace gxl::app {

struct FlagSpec {
  std::string name;  // "--out"
  bool takes_value;  // false for switches such as "--resume"
  std::string help;  // one line for --help
};

class Args {
 public:
  // Parses argv[first..]; throws gxl::Error for an unknown flag or a flag without its value.
  Args(const std::string& command, const std::vector<FlagSpec>& spec, int argc, char** argv, int first);

  bool help() const { return help_; }
  bool has(const std::string& flag) const { return values_.count(flag) > 0; }
  std::string str(const std::string& flag) const;  // required
  std::string str(const std::string& flag, const std::string& dflt) const;
  long long integer(const std::string& flag, long long dflt) const;  // "--steps abc" is an error
  double real(const std::string& flag, double dflt) const;
  std::vector<std::string> all(const std::string& flag) const;  // every value of a repeated flag, in order
  const std::vector<std::string>& positional() const { return positional_; }
  std::string usage(const std::string& synopsis, const std::string& examples) const;

 private:
  std::string command_;
  std::vector<FlagSpec> spec_;
  std::map<std::string, std::string> values_;  // the last value of each flag
  std::map<std::string, std::vector<std::string>> all_;
  std::vector<std::string> positional_;
  bool help_ = false;
};

}  // namespace gxl::app
