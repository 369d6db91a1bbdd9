// The user's control signal: a path on the ground given as waypoints with
// speeds, which the controller follows (docs/controller.md, "Paths").
//
// Path file (JSON), lengths in cm, speeds in cm/s:
//   {"waypoints": [{"x": 0, "z": 0, "speed": 120}, {"x": 0, "z": 500}, ...],
//    "closed": false}
// A waypoint's speed holds along the segment that starts there (default: the
// previous waypoint's, or --speed for the first); "closed" joins the last
// waypoint back to the first.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace funphase::control {

struct Waypoint {
  double x = 0, z = 0;  // cm
  double speed = 0;     // cm/s along the segment starting here, >= 0
};

class ControlPath {
 public:
  // Throws funphase::Error when fewer than 2 waypoints, a segment of zero
  // length, or a negative / non-finite value.
  ControlPath(std::vector<Waypoint> points, bool closed, const std::string& source = "path");

  double length() const { return cumulative_.back(); }  // cm
  bool closed() const { return closed_; }
  const std::vector<Waypoint>& waypoints() const { return points_; }

  struct Point {
    double x = 0, z = 0;   // cm
    double yaw = 0;        // tangent direction atan2(dx, dz), radians
    double speed = 0;      // cm/s
    double s = 0;          // arc length from the start, cm
  };
  // The point at arc length s (wrapped on closed paths, clamped on open ones).
  Point at(double s) const;
  // The closest point to (x, z); `distance` receives its distance (cm).
  Point closest(double x, double z, double* distance = nullptr) const;

 private:
  std::vector<Waypoint> points_;
  std::vector<double> cumulative_;  // arc length at the start of each segment, last = total
  bool closed_;
  int64_t segments() const;
};

// The built-in paths, starting at the origin heading +Z: "line" (straight,
// long enough for `seconds` at `speed` plus 20 %), "circle" (radius so one
// lap takes `seconds`, at least 100 cm; turning left), "zigzag" (legs of 2 s
// at `speed`, ±45° from +Z). Any other value is read as a path file.
// Throws funphase::Error for an unknown kind that is no existing .json file,
// and funphase::InputError naming the file for a malformed one.
ControlPath make_path(const std::string& kind, double speed, double seconds);
ControlPath load_path_file(const std::filesystem::path& file, double default_speed);

}  // namespace funphase::control
