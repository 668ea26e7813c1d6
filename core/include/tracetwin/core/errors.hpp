#pragma once

#include <stdexcept>
#include <string>

namespace tracetwin::core {

/// A pipeline stage could not do its work on this input. what() is "STAGE: message".
class StageError : public std::runtime_error {
 public:
  StageError(std::string stage, const std::string& message)
      : std::runtime_error(stage + ": " + message), stage_(std::move(stage)), detail_(message) {}
  const std::string& stage() const { return stage_; }
  /// The message without the stage's name.
  const std::string& detail() const { return detail_; }

 private:
  std::string stage_;
  std::string detail_;
};

}  // namespace tracetwin::core
