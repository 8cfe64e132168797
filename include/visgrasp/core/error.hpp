// Errors that a user's bad input raises: each names the file, the field and the offending value,
// so the command-line tool can print one line and exit with code 2.
#pragma once

#include <charconv>
#include <sstream>
#include <stdexcept>
#include <string>
#include <type_traits>

namespace visgrasp::core {

/// What went wrong, coarsely: the tool maps every kind to exit code 2.
enum class ErrorKind {
  kInvalidInput,  ///< a value is out of range or inconsistent (options, calibration, geometry)
  kIo,            ///< a file is missing, unreadable or unwritable
  kParse,         ///< a file exists but its content is malformed
};

/// \brief A user's error: carries the file (may be empty), the field (may be empty), the value
/// (may be empty) and the reason. what() is the one-line message "file: field = value: reason".
class Error : public std::runtime_error {
 public:
  Error(ErrorKind kind, std::string file, std::string field, std::string value, std::string reason);

  ErrorKind kind() const { return kind_; }
  const std::string& file() const { return file_; }
  const std::string& field() const { return field_; }
  const std::string& value() const { return value_; }
  const std::string& reason() const { return reason_; }

 private:
  ErrorKind kind_;
  std::string file_, field_, value_, reason_;
};

/// Formats any streamable value for an error message; floating-point values in the shortest
/// form that reads back to the same number (0.9, not 0.90000000000000002).
template <typename T>
std::string ToText(const T& value) {
  if constexpr (std::is_floating_point_v<T>) {
    char buf[64];
    const auto r = std::to_chars(buf, buf + sizeof buf, value);
    return std::string(buf, r.ptr);
  } else {
    std::ostringstream out;
    out << value;
    return out.str();
  }
}

[[noreturn]] void ThrowInvalid(const std::string& file, const std::string& field,
                               const std::string& value, const std::string& reason);
[[noreturn]] void ThrowIo(const std::string& file, const std::string& reason);
[[noreturn]] void ThrowParse(const std::string& file, const std::string& field,
                             const std::string& reason);

/// Collects violated constraints of an options struct: the Validate() pattern.
/// \code
///   core::Validator v("ReconstructionOptions");
///   v.Require(mass > 0, "mass", mass, "must be > 0");
///   v.Throw();  // throws core::Error naming the first violated field, if any
/// \endcode
class Validator {
 public:
  explicit Validator(std::string owner, std::string file = {})
      : owner_(std::move(owner)), file_(std::move(file)) {}

  /// A floating-point value must also be finite: NaN and infinity fail every rule (a rule
  /// such as "must be >= 0" would otherwise let infinity through into the arithmetic).
  template <typename T>
  Validator& Require(bool ok, const std::string& field, const T& value, const std::string& rule) {
    bool finite = true;
    if constexpr (std::is_floating_point_v<T>) finite = value - value == 0;  // false: NaN, inf
    if ((!ok || !finite) && message_.empty()) {
      field_ = owner_.empty() ? field : owner_ + "." + field;
      value_ = ToText(value);
      message_ = finite ? rule : "not a finite number (" + rule + ")";
    }
    return *this;
  }
  bool ok() const { return message_.empty(); }
  /// "Owner.field = value: rule", or empty when every constraint holds.
  std::string Message() const;
  /// Throws core::Error (kInvalidInput) when a constraint failed.
  void Throw() const;

 private:
  std::string owner_, file_, field_, value_, message_;
};

/// Aborts on a broken internal invariant (a bug, never a user's error).
#define VISGRASP_ASSERT(cond)                                                       \
  do {                                                                              \
    if (!(cond)) ::visgrasp::core::internal::AssertFail(#cond, __FILE__, __LINE__); \
  } while (false)

namespace internal {
[[noreturn]] void AssertFail(const char* cond, const char* file, int line);
}  // namespace internal

}  // namespace visgrasp::core
