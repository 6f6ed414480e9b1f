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
class Decoder;

namespace detail {
template <class Ar, class T>
concept HasSerialize = requires(Ar& ar, T& t) { serialize(ar, t); };
}  // namespace detail

/// Counts the bytes Encoder would write: the same walk over the same serialize().
class Sizer {
 public:
  template <class... T>
  void operator()(const T&... v) {
    (add(v), ...);
  }
  std::size_t size() const { return n_; }

 private:
  template <class T>
  void add(const T& v) {
    if constexpr (std::is_same_v<T, Signal> || std::is_same_v<T, bool>) {
      n_ += 1;
    } else if constexpr (std::is_enum_v<T>) {
      n_ += sizeof(std::underlying_type_t<T>);
    } else if constexpr (std::is_arithmetic_v<T>) {
      n_ += sizeof(T);
    } else if constexpr (requires { std::tuple_size<T>::value; typename T::value_type; }) {
      for (const auto& e : v) add(e);
    } else if constexpr (requires { v.size(); v.data(); typename T::value_type; }) {
      n_ += sizeof(std::uint32_t);
      for (const auto& e : v) add(e);
    } else {
      serialize(*this, const_cast<T&>(v));
    }
  }
  std::size_t n_ = 0;
};

/// Appends the encoding of values to a byte vector. The outermost call sizes the
/// vector once (Sizer) and then writes through a cursor.
class Encoder {
 public:
  explicit Encoder(std::vector<std::uint8_t>& out) : out_(out) {}

  template <class... T>
  void operator()(const T&... v) {
    if (depth_++ == 0) {
      Sizer sizer;
      sizer(v...);
      pos_ = out_.size();
      out_.resize(pos_ + sizer.size());
    }
    (put(v), ...);
    --depth_;
  }

 private:
  template <class T>
  void put(const T& v) {
    if constexpr (std::is_same_v<T, Signal>) {
      out_[pos_++] = 0;
    } else if constexpr (std::is_same_v<T, bool>) {
      out_[pos_++] = v ? 1 : 0;
    } else if constexpr (std::is_enum_v<T>) {
      put(static_cast<std::underlying_type_t<T>>(v));
    } else if constexpr (std::is_arithmetic_v<T>) {
      static_assert(std::endian::native == std::endian::little, "encoder assumes little-endian");
      std::memcpy(out_.data() + pos_, &v, sizeof(T));
      pos_ += sizeof(T);
    } else if constexpr (requires { std::tuple_size<T>::value; typename T::value_type; }) {
      for (const auto& e : v) put(e);  // std::array
    } else if constexpr (requires { v.size(); v.data(); typename T::value_type; }) {
      put(static_cast<std::uint32_t>(v.size()));  // std::vector, std::string
      for (const auto& e : v) put(e);
    } else {
      static_assert(detail::HasSerialize<Encoder, T>,
                    "message type needs `template <class Ar> void serialize(Ar&, T&)`");
      serialize(*this, const_cast<T&>(v));  // serialize only reads when encoding
    }
  }
  std::vector<std::uint8_t>& out_;
  std::size_t pos_ = 0;
  int depth_ = 0;
};

/// Reads values back from bytes made by Encoder.
class Decoder {
 public:
  explicit Decoder(std::span<const std::uint8_t> in) : in_(in) {}

  template <class... T>
  void operator()(T&... v) {
    (get(v), ...);
  }
  std::size_t remaining() const { return in_.size() - pos_; }

 private:
  void need(std::size_t n) const {
    if (remaining() < n) [[unlikely]] truncated(n);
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
  Decoder d(bytes);
  d(v);
  if (d.remaining() != 0) {
    throw DecodeError("decode: " + std::to_string(d.remaining()) + " bytes left over of " +
                      std::to_string(bytes.size()));
  }
}

}  // namespace csp
