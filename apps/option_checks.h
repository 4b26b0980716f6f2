#pragma once
// Range checks for numeric command-line options, run by po::notify, so that a bad value is
// reported like any other bad option: "moire_grab: --frames must be >= 0, got -1 (see --help)",
// exit code 2. Counts and seeds are parsed as signed integers on purpose: Boost reads "-1" into
// an unsigned option as its wrap-around (SIZE_MAX), which would turn a typo into an endless run.
#include <boost/program_options.hpp>

#include <functional>
#include <sstream>
#include <string>

namespace moire_cli {

template <typename T>
std::function<void(const T&)> atLeast(const std::string& option, T min) {
  return [option, min](const T& v) {
    if (!(v >= min)) {  // written so that NaN fails too
      std::ostringstream s;
      s << "--" << option << " must be >= " << min << ", got " << v;
      throw boost::program_options::error(s.str());
    }
  };
}

template <typename T>
std::function<void(const T&)> above(const std::string& option, T min) {
  return [option, min](const T& v) {
    if (!(v > min)) {
      std::ostringstream s;
      s << "--" << option << " must be > " << min << ", got " << v;
      throw boost::program_options::error(s.str());
    }
  };
}

template <typename T>
std::function<void(const T&)> between(const std::string& option, T min, T max) {
  return [option, min, max](const T& v) {
    if (!(v >= min && v <= max)) {
      std::ostringstream s;
      s << "--" << option << " must be " << min << " to " << max << ", got " << v;
      throw boost::program_options::error(s.str());
    }
  };
}
}  // namespace moire_cli
