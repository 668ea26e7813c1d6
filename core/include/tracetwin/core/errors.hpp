#pragma once

#include <stdexcept>
#include <string>

namespace tracetwin::core {

/// A pipeline stage could not do its work on this input. what() is "STAGE: message".
class StageError : public std::runtime_error {
 public:
  StageError(std::string stage, const std::string& message)
      : std::runtime_error(stage + ": " + message), stage_(std::move(stage)) {}
  const std::string& stage() const { return stage_; }

 private:
  std::string stage_;
};

}  // namespace tracetwin::core
