// Little-endian packing for the drivers' wire protocols (NatNet, simple_message). Internal.
#pragma once

#include <cstdint>
#include <cstring>
#include <string>
#include <type_traits>
#include <vector>

namespace tracetwin::drivers::wire {

class Writer {
 public:
  template <class T>
  void put(T v) {
    static_assert(std::is_arithmetic_v<T>);
    std::uint8_t b[sizeof(T)];
    std::memcpy(b, &v, sizeof(T));  // x86-64 and ARM Linux are little-endian, like the wire
    buf_.insert(buf_.end(), b, b + sizeof(T));
  }
  void cstring(const std::string& s) {
    buf_.insert(buf_.end(), s.begin(), s.end());
    buf_.push_back(0);
  }
  void bytes(const std::uint8_t* p, std::size_t n) { buf_.insert(buf_.end(), p, p + n); }
  void zeros(std::size_t n) { buf_.insert(buf_.end(), n, 0); }
  std::size_t size() const { return buf_.size(); }
  /// Overwrites an int32 written earlier (a byte size known only afterwards).
  void patch_i32(std::size_t at, std::int32_t v) { std::memcpy(buf_.data() + at, &v, 4); }
  std::vector<std::uint8_t>& data() { return buf_; }

 private:
  std::vector<std::uint8_t> buf_;
};

/// Bounded reader: every read past the end throws Error (the protocol's DecodeError) naming
/// what was being read, the offset and the size.
template <class Error>
class Reader {
 public:
  Reader(const std::uint8_t* p, std::size_t n, std::string what)
      : p_(p), n_(n), what_(std::move(what)) {}
  template <class T>
  T get(const char* field) {
    need(sizeof(T), field);
    T v;
    std::memcpy(&v, p_ + off_, sizeof(T));
    off_ += sizeof(T);
    return v;
  }
  std::string cstring(const char* field) {
    const void* z = off_ < n_ ? std::memchr(p_ + off_, 0, n_ - off_) : nullptr;
    if (!z) throw Error(what_ + ": unterminated string '" + field + "' at byte " + at());
    const auto len = static_cast<std::size_t>(static_cast<const std::uint8_t*>(z) - (p_ + off_));
    std::string s(reinterpret_cast<const char*>(p_ + off_), len);
    off_ += len + 1;
    return s;
  }
  void skip(std::size_t k, const char* field) {
    need(k, field);
    off_ += k;
  }
  /// A count read from the wire, checked against what the rest of the packet can hold.
  std::size_t count(const char* field, std::size_t min_item_bytes) {
    const auto c = get<std::int32_t>(field);
    if (c < 0) throw Error(what_ + ": negative " + field + " (" + std::to_string(c) + ")");
    if (min_item_bytes > 0 && static_cast<std::size_t>(c) > remaining() / min_item_bytes) {
      throw Error(what_ + ": " + field + " " + std::to_string(c) + " needs more than the " +
                  std::to_string(remaining()) + " bytes left (truncated or corrupt)");
    }
    return static_cast<std::size_t>(c);
  }
  std::size_t offset() const { return off_; }
  std::size_t remaining() const { return n_ - off_; }
  std::string at() const { return std::to_string(off_) + " of " + std::to_string(n_); }
  const std::string& what() const { return what_; }

 private:
  void need(std::size_t k, const char* field) {
    if (n_ - off_ < k) {
      throw Error(what_ + ": truncated reading '" + field + "' (" + std::to_string(k) +
                  " bytes at byte " + at() + ")");
    }
  }
  const std::uint8_t* p_;
  std::size_t n_, off_ = 0;
  std::string what_;
};

}  // namespace tracetwin::drivers::wire
