#include "sim/params.hpp"

#include <doctest/doctest.h>

#include <stdexcept>

TEST_CASE("the default parameters are valid") { CHECK_NOTHROW(sim::default_params().validate()); }

TEST_CASE("a bad parameter is named with its value and valid range") {
  auto message = [](auto change) {
    sim::PlantParams p = sim::default_params();
    change(p);
    try {
      p.validate();
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("valid");
  };
  CHECK(message([](auto& p) { p.ball.mass_kg = -1; }) == "plant parameter ball.mass_kg = -1 is out of range; valid: > 0");
  CHECK(message([](auto& p) { p.ball.restitution = 1.5; }) ==
        "plant parameter ball.restitution = 1.5 is out of range; valid: 0 to 1");
  CHECK(message([](auto& p) { p.arm.paddle.mass_kg = 0; }) ==
        "plant parameter arm.paddle.mass_kg = 0 is out of range; valid: > 0");
  CHECK(message([](auto& p) { p.arm.torque_limit_Nm[1] = -5; }) ==
        "plant parameter arm.torque_limit_Nm[1] = -5 is out of range; valid: > 0");
  CHECK(message([](auto& p) { p.cameras[1].look_at_m = sim::Vec3(3.0, -2.2, 0.6); }) ==
        "plant parameter cameras[1] (right): the camera cannot see the target apex (0.500, 0.000, 0.680), which is "
        "behind it; valid: a pose that puts it inside the 512x256 field, 10 pixels from its edges");
  CHECK(message([](auto& p) { p.cameras[0].look_at_m = sim::Vec3(0.5, 0.0, 1.2); }) ==
        "plant parameter cameras[0] (left): the camera cannot see the impact point (0.500, 0.000, 0.080), which "
        "falls at pixel (255.5, 398.3); valid: a pose that puts it inside the 512x256 field, 10 pixels from its edges");
}
