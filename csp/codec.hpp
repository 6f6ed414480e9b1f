// csp/codec.hpp: the one byte encoding of every message type, for links and DDS.
//
// Arithmetic types and enums are written little-endian at their own width; std::array
// element by element; std::vector and std::string as a u32 count then the elements.
// A struct takes part by providing, next to it, a function found by ADL:
//
//   template <class Ar> void serialize(Ar& ar, BallEstimate& m) { ar(m.time, m.p, m.v); }
//
// The same function serves encoding and decoding, so the two cannot drift apart.
// The encoded size is what sets a message's time on a link.
#pragma once

#include <array>
#include <bit>
#include <cstdint>
#include <cstring>
#include <memory>
#include <span>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

namespace csp {

/// An empty message: occam's SIGNAL. It takes one byte on a link, as a BOOL would.
struct Signal {
  friend bool operator==(Signal, Signal) { return true; }
};

/// Thrown when bytes do not decode to the expected type.
class DecodeError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class Encoder;

namespace detail {
template <class Ar, class T>
concept HasSerialize = requires(Ar& ar, T& t) { serialize(ar, t); };
}  // namespace detail

namespace detail {
/// The walk over values that Encoder makes twice: counting bytes (Write = false), so
/// that the vector is sized once, then writing them at `out`. One walk, one serialize().
template <bool Write>
class EncodeWalk {
 public:
  explicit EncodeWalk(std::uint8_t* out) : out_(out) {}

  template <class... T>
  void operator()(const T&... v) {
    (put(v), ...);
  }
  std::size_t size() const { return pos_; }
  /// Whether the values walked hold no vector or string, so that every value of their
  /// types encodes to size() bytes.
  bool fixed() const { return fixed_; }

 private:
  template <class T>
  void put(const T& v) {
    if constexpr (std::is_same_v<T, Signal>) {
      put(std::uint8_t{0});
    } else if constexpr (std::is_same_v<T, bool>) {
      put(static_cast<std::uint8_t>(v ? 1 : 0));
    } else if constexpr (std::is_enum_v<T>) {
      put(static_cast<std::underlying_type_t<T>>(v));
    } else if constexpr (std::is_arithmetic_v<T>) {
      static_assert(std::endian::native == std::endian::little, "encoder assumes little-endian");
      if constexpr (Write) std::memcpy(out_ + pos_, &v, sizeof(T));
      pos_ += sizeof(T);
    } else if constexpr (requires { std::tuple_size<T>::value; typename T::value_type; }) {
      for (const auto& e : v) put(e);  // std::array
    } else if constexpr (requires { v.size(); v.data(); typename T::value_type; }) {
      fixed_ = false;
      put(static_cast<std::uint32_t>(v.size()));  // std::vector, std::string
      for (const auto& e : v) put(e);
    } else {
      static_assert(HasSerialize<EncodeWalk, T>, "message type needs `template <class Ar> void serialize(Ar&, T&)`");
      serialize(*this, const_cast<T&>(v));  // serialize only reads when encoding
    }
  }
  std::uint8_t* out_;
  std::size_t pos_ = 0;
  bool fixed_ = true;
};
}  // namespace detail

/// Appends the encoding of values to a byte vector, sizing it once.
class Encoder {
 public:
  explicit Encoder(std::vector<std::uint8_t>& out) : out_(out) {}

  template <class... T>
  void operator()(const T&... v) {
    detail::EncodeWalk<false> count(nullptr);
    count(v...);
    const std::size_t start = out_.size();
    out_.resize(start + count.size());
    detail::EncodeWalk<true> write(out_.data() + start);
    write(v...);
  }

 private:
  std::vector<std::uint8_t>& out_;
};

/// One message's bytes, reused message after message (a channel's link buffer):
/// unlike a std::vector it does not zero what is about to be written.
class MessageBytes {
 public:
  /// n bytes to write, the old contents gone; grows only when n exceeds the capacity.
  std::uint8_t* reset(std::size_t n) {
    if (n > capacity_) {
      data_ = std::make_unique_for_overwrite<std::uint8_t[]>(n);
      capacity_ = n;
    }
    size_ = n;
    return data_.get();
  }
  std::span<const std::uint8_t> bytes() const { return {data_.get(), size_}; }
  std::size_t size() const { return size_; }

 private:
  std::unique_ptr<std::uint8_t[]> data_;
  std::size_t size_ = 0, capacity_ = 0;
};

/// Encodes `v` into `out`, replacing what it held.
template <class T>
void encode_into(MessageBytes& out, const T& v) {
  detail::EncodeWalk<false> count(nullptr);
  count(v);
  detail::EncodeWalk<true> write(out.reset(count.size()));
  write(v);
}

namespace detail {
/// Reads values back from bytes made by Encoder. Checked: every field's bytes are
/// checked to be there. Unchecked: the caller has checked the whole message's size
/// against a type whose encoding has a fixed size (fixed_size() below).
template <bool Checked>
class DecodeWalk {
 public:
  explicit DecodeWalk(std::span<const std::uint8_t> in) : in_(in) {}

  template <class... T>
  void operator()(T&... v) {
    (get(v), ...);
  }
  std::size_t remaining() const { return in_.size() - pos_; }

 private:
  void need(std::size_t n) const {
    if constexpr (Checked) {
      if (remaining() < n) [[unlikely]] truncated(n);
    }
  }
  [[noreturn, gnu::cold, gnu::noinline]] void truncated(std::size_t n) const {
    throw DecodeError("decode: message truncated: needed " + std::to_string(n) + " more bytes at offset " +
                      std::to_string(pos_) + " of " + std::to_string(in_.size()));
  }
  template <class T>
  void get(T& v) {
    if constexpr (std::is_same_v<T, Signal>) {
      need(1);
      ++pos_;
    } else if constexpr (std::is_same_v<T, bool>) {
      need(1);
      v = in_[pos_++] != 0;
    } else if constexpr (std::is_enum_v<T>) {
      std::underlying_type_t<T> u{};
      get(u);
      v = static_cast<T>(u);
    } else if constexpr (std::is_arithmetic_v<T>) {
      need(sizeof(T));
      std::memcpy(&v, in_.data() + pos_, sizeof(T));
      pos_ += sizeof(T);
    } else if constexpr (requires { std::tuple_size<T>::value; typename T::value_type; }) {
      for (auto& e : v) get(e);
    } else if constexpr (requires { v.size(); v.resize(0); typename T::value_type; }) {
      // Never reached unchecked: a type with a container has no fixed size.
      if constexpr (!Checked) throw DecodeError("decode: a container in a message of fixed size");
      std::uint32_t n = 0;
      get(n);
      need(n);  // every element takes at least one byte: refuse absurd counts early
      v.resize(n);
      for (auto& e : v) get(e);
    } else {
      serialize(*this, v);
    }
  }
  std::span<const std::uint8_t> in_;
  std::size_t pos_ = 0;
};

/// The size of T's encoding if every value of T has the same (no vector or string
/// inside), else 0: the counting walk over a T.
template <class T>
std::size_t fixed_size() {
  static const std::size_t size = [] {
    const T v{};
    EncodeWalk<false> count(nullptr);
    count(v);
    return count.fixed() ? count.size() : 0;
  }();
  return size;
}
}  // namespace detail

/// Reads values back from bytes made by Encoder.
using Decoder = detail::DecodeWalk<true>;

/// The bytes of `v`.
template <class T>
std::vector<std::uint8_t> encode(const T& v) {
  std::vector<std::uint8_t> out;
  Encoder enc(out);
  enc(v);
  return out;
}

/// Decodes `bytes` into `v`; throws DecodeError if they are short or too long.
template <class T>
void decode(std::span<const std::uint8_t> bytes, T& v) {
  if constexpr (std::is_default_constructible_v<T>) {
    // A type of fixed size (most messages): one check of the size, then no more.
    const std::size_t fixed = detail::fixed_size<T>();
    if (fixed != 0 && bytes.size() == fixed) {
      detail::DecodeWalk<false> d(bytes);
      d(v);
      return;
    }
  }
  Decoder d(bytes);
  d(v);
  if (d.remaining() != 0) {
    throw DecodeError("decode: " + std::to_string(d.remaining()) + " bytes left over of " +
                      std::to_string(bytes.size()));
  }
}

}  // namespace csp
