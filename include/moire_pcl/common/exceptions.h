#pragma once
/// \file Typed exceptions thrown by the library. Apps catch `moire_pcl::Error` and report
/// `what()`; every message says what was wrong and, where there is one, which key or file.
#include <stdexcept>
#include <string>

namespace moire_pcl {

/// Base of every exception the library throws.
class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// A rig file or rig description is invalid. `key()` names the offending rig-file key.
class RigError : public Error {
 public:
  RigError(const std::string& key, const std::string& problem)
      : Error("rig: '" + key + "': " + problem), key_(key) {}
  const std::string& key() const noexcept { return key_; }

 private:
  std::string key_;
};

/// An input image is missing, unreadable, empty or does not fit the rig.
class ImageError : public Error {
 public:
  using Error::Error;
};

/// A parameter struct holds a value outside its documented domain.
class ParameterError : public Error {
 public:
  using Error::Error;
};

/// A simulated scene cannot be built (unknown name, bad dimensions, ...).
class SceneError : public Error {
 public:
  using Error::Error;
};

/// A calibration cannot be computed from its input (no board found, too few usable views, stripe
/// correspondence between plane views ambiguous, ...).
class CalibrationError : public Error {
 public:
  using Error::Error;
};

/// Reading or writing a file failed.
class IoError : public Error {
 public:
  using Error::Error;
};

/// An object was used in a state that does not allow the call (e.g. a grabber restarted from one
/// of its own callbacks).
class StateError : public Error {
 public:
  using Error::Error;
};

}  // namespace moire_pcl
