#include "visgrasp/core/error.hpp"

#include <cstdio>
#include <cstdlib>

namespace visgrasp::core {
namespace {

std::string Compose(const std::string& file, const std::string& field, const std::string& value,
                    const std::string& reason) {
  std::string out;
  if (!file.empty()) out.append(file).append(": ");
  if (!field.empty()) {
    out.append(field);
    if (!value.empty()) out.append(" = ").append(value);
    out.append(": ");
  }
  out.append(reason);
  // One line, always: a value copied from a file may hold a newline.
  for (char& c : out) {
    if (c == '\n' || c == '\r') c = ' ';
  }
  return out;
}

}  // namespace

Error::Error(ErrorKind kind, std::string file, std::string field, std::string value,
             std::string reason)
    : std::runtime_error(Compose(file, field, value, reason)),
      kind_(kind),
      file_(std::move(file)),
      field_(std::move(field)),
      value_(std::move(value)),
      reason_(std::move(reason)) {}

void ThrowInvalid(const std::string& file, const std::string& field, const std::string& value,
                  const std::string& reason) {
  throw Error(ErrorKind::kInvalidInput, file, field, value, reason);
}

void ThrowIo(const std::string& file, const std::string& reason) {
  throw Error(ErrorKind::kIo, file, "", "", reason);
}

void ThrowParse(const std::string& file, const std::string& field, const std::string& reason) {
  throw Error(ErrorKind::kParse, file, field, "", reason);
}

std::string Validator::Message() const {
  if (message_.empty()) return {};
  return field_ + " = " + value_ + ": " + message_;
}

void Validator::Throw() const {
  if (!message_.empty()) throw Error(ErrorKind::kInvalidInput, file_, field_, value_, message_);
}

namespace internal {
void AssertFail(const char* cond, const char* file, int line) {
  std::fprintf(stderr, "visgrasp: internal error: %s failed at %s:%d\n", cond, file, line);
  std::abort();
}
}  // namespace internal

}  // namespace visgrasp::core
