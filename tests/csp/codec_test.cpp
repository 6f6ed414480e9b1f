#include "csp/codec.hpp"

#include <doctest/doctest.h>

#include <array>
#include <string>
#include <vector>

namespace {
enum class Mode : std::uint8_t { off = 0, on = 3 };
struct Sample {
  double t = 0;
  std::array<float, 3> p{};
  std::vector<std::int16_t> pixels;
  Mode mode = Mode::off;
  std::string label;
  bool operator==(const Sample&) const = default;
};
template <class Ar>
void serialize(Ar& ar, Sample& s) {
  ar(s.t, s.p, s.pixels, s.mode, s.label);
}
}  // namespace

TEST_CASE("a struct round-trips through its encoding") {
  const Sample s{1.25, {1.f, -2.f, 3.5f}, {7, -8}, Mode::on, "ball"};
  const auto bytes = csp::encode(s);
  CHECK(bytes.size() == 8 + 12 + (4 + 4) + 1 + (4 + 4));
  Sample back;
  csp::decode(bytes, back);
  CHECK(back == s);
}

TEST_CASE("arithmetic values take their own width, little-endian") {
  CHECK(csp::encode(std::uint32_t{0x01020304}) == std::vector<std::uint8_t>{4, 3, 2, 1});
  CHECK(csp::encode(csp::Signal{}).size() == 1);
  CHECK(csp::encode(true) == std::vector<std::uint8_t>{1});
}

TEST_CASE("short or overlong bytes are refused") {
  const auto bytes = csp::encode(std::array<double, 2>{1, 2});
  std::array<double, 2> a{};
  CHECK_THROWS_WITH_AS(csp::decode(std::span(bytes).first(12), a),
                       "decode: message truncated: needed 8 more bytes at offset 8 of 12", csp::DecodeError);
  double d = 0;
  CHECK_THROWS_WITH_AS(csp::decode(bytes, d), "decode: 8 bytes left over of 16", csp::DecodeError);
  std::vector<std::uint8_t> absurd = csp::encode(std::uint32_t{1'000'000});
  std::vector<std::uint8_t> v;
  CHECK_THROWS_AS(csp::decode(absurd, v), csp::DecodeError);
}

namespace {
struct Fixed {  // no container: every value encodes to the same 1 + 8 + 3 × 4 + 1 bytes
  bool on = false;
  double t = 0;
  std::array<float, 3> p{};
  Mode mode = Mode::off;
  bool operator==(const Fixed&) const = default;
};
template <class Ar>
void serialize(Ar& ar, Fixed& f) {
  ar(f.on, f.t, f.p, f.mode);
}
}  // namespace

TEST_CASE("a struct of fixed size round-trips, and short or long bytes of it are still refused") {
  const Fixed f{true, -3.5, {1.f, 2.f, -0.25f}, Mode::on};
  const auto bytes = csp::encode(f);
  CHECK(bytes.size() == 22);
  Fixed back;
  csp::decode(bytes, back);
  CHECK(back == f);
  CHECK_THROWS_WITH_AS(csp::decode(std::span(bytes).first(21), back),
                       "decode: message truncated: needed 1 more bytes at offset 21 of 21", csp::DecodeError);
  auto longer = bytes;
  longer.push_back(0);
  CHECK_THROWS_WITH_AS(csp::decode(longer, back), "decode: 1 bytes left over of 23", csp::DecodeError);
}
