#include "funphase/control/path.h"

#include <algorithm>
#include <cmath>
#include <fstream>

#include <nlohmann/json.hpp>

#include "funphase/core/atomic_file.h"
#include "funphase/core/error.h"
#include "funphase/core/json_reader.h"

namespace funphase::control {
namespace fs = std::filesystem;
using nlohmann::json;

ControlPath::ControlPath(std::vector<Waypoint> points, bool closed, const std::string& source)
    : points_(std::move(points)), closed_(closed) {
  if (points_.size() < 2) throw Error(source + ": a path needs at least 2 waypoints");
  for (size_t i = 0; i < points_.size(); ++i) {
    const auto& p = points_[i];
    if (!std::isfinite(p.x) || !std::isfinite(p.z) || !std::isfinite(p.speed) || p.speed < 0) {
      throw Error(source + ": waypoint " + std::to_string(i) + " needs finite x, z and a speed >= 0");
    }
  }
  cumulative_.push_back(0);
  for (int64_t s = 0; s < segments(); ++s) {
    const auto& a = points_[static_cast<size_t>(s)];
    const auto& b = points_[static_cast<size_t>((s + 1) % static_cast<int64_t>(points_.size()))];
    const double len = std::hypot(b.x - a.x, b.z - a.z);
    if (!(len > 1e-6)) throw Error(source + ": waypoints " + std::to_string(s) + " and " + std::to_string(s + 1) +
                                   " are at the same place");
    cumulative_.push_back(cumulative_.back() + len);
  }
}

int64_t ControlPath::segments() const {
  const auto n = static_cast<int64_t>(points_.size());
  return closed_ ? n : n - 1;
}

ControlPath::Point ControlPath::at(double s) const {
  const double total = length();
  if (closed_) {
    s = std::fmod(s, total);
    if (s < 0) s += total;
  } else {
    s = std::clamp(s, 0.0, total);
  }
  auto it = std::upper_bound(cumulative_.begin(), cumulative_.end(), s);
  int64_t seg = std::clamp<int64_t>(static_cast<int64_t>(it - cumulative_.begin()) - 1, 0, segments() - 1);
  const auto& a = points_[static_cast<size_t>(seg)];
  const auto& b = points_[static_cast<size_t>((seg + 1) % static_cast<int64_t>(points_.size()))];
  const double len = cumulative_[static_cast<size_t>(seg) + 1] - cumulative_[static_cast<size_t>(seg)];
  const double u = std::clamp((s - cumulative_[static_cast<size_t>(seg)]) / len, 0.0, 1.0);
  Point p;
  p.x = a.x + u * (b.x - a.x);
  p.z = a.z + u * (b.z - a.z);
  p.yaw = std::atan2(b.x - a.x, b.z - a.z);
  // Past the end of an open path the target stands still.
  p.speed = (!closed_ && s >= total) ? 0.0 : a.speed;
  p.s = s;
  return p;
}

ControlPath::Point ControlPath::closest(double x, double z, double* distance) const {
  double best = INFINITY, best_s = 0;
  for (int64_t seg = 0; seg < segments(); ++seg) {
    const auto& a = points_[static_cast<size_t>(seg)];
    const auto& b = points_[static_cast<size_t>((seg + 1) % static_cast<int64_t>(points_.size()))];
    const double dx = b.x - a.x, dz = b.z - a.z, len2 = dx * dx + dz * dz;
    const double u = std::clamp(((x - a.x) * dx + (z - a.z) * dz) / len2, 0.0, 1.0);
    const double d = std::hypot(a.x + u * dx - x, a.z + u * dz - z);
    if (d < best) {
      best = d;
      best_s = cumulative_[static_cast<size_t>(seg)] + u * std::sqrt(len2);
    }
  }
  if (distance) *distance = best;
  return at(best_s);
}

ControlPath load_path_file(const fs::path& file, double default_speed) {
  json j;
  try {
    j = json::parse(read_file(file));
  } catch (const json::exception& e) {
    throw InputError(file.string(), 0, std::string("malformed JSON: ") + e.what());
  }
  return read_naming_file(file.string(), "bad waypoint", [&] {
    if (!j.is_object() || !j.contains("waypoints") || !j.at("waypoints").is_array()) {
      throw InputError(file.string(), 0, "expected an object with a \"waypoints\" array");
    }
    std::vector<Waypoint> points;
    double speed = default_speed;
    for (const auto& w : j.at("waypoints")) {
      Waypoint p;
      p.x = w.at("x").get<double>();
      p.z = w.at("z").get<double>();
      if (w.contains("speed")) speed = w.at("speed").get<double>();
      p.speed = speed;
      points.push_back(p);
    }
    return ControlPath(std::move(points), j.value("closed", false), file.string());
  });
}

ControlPath make_path(const std::string& kind, double speed, double seconds) {
  if (!(speed > 0) || !std::isfinite(speed)) throw Error("--speed must be > 0 cm/s");
  if (!(seconds > 0) || !std::isfinite(seconds)) throw Error("--seconds must be > 0");
  std::vector<Waypoint> points;
  if (kind == "line") {
    points = {{0, 0, speed}, {0, std::max(100.0, 1.2 * speed * seconds), speed}};
    return ControlPath(points, false, "line");
  }
  if (kind == "circle") {
    const double radius = std::max(100.0, speed * seconds / (2 * M_PI));
    const int n = 72;
    // Centre at (radius, 0): the circle passes through the origin heading +Z
    // and turns toward +X (the character's left).
    for (int i = 0; i < n; ++i) {
      const double a = 2 * M_PI * i / n;
      points.push_back({radius - radius * std::cos(a), radius * std::sin(a), speed});
    }
    return ControlPath(points, true, "circle");
  }
  if (kind == "zigzag") {
    const double leg = speed * 2.0;
    const int legs = std::max(2, static_cast<int>(std::ceil(1.2 * speed * seconds / leg)) + 1);
    double x = 0, z = 0;
    points.push_back({x, z, speed});
    for (int i = 0; i < legs; ++i) {
      const double a = (i % 2 == 0 ? 1 : -1) * M_PI / 4;
      x += leg * std::sin(a);
      z += leg * std::cos(a);
      points.push_back({x, z, speed});
    }
    return ControlPath(points, false, "zigzag");
  }
  const fs::path file(kind);
  if (file.extension() == ".json" && fs::is_regular_file(file)) return load_path_file(file, speed);
  throw Error("unknown path '" + kind + "': expected circle, line, zigzag or an existing FILE.json");
}

}  // namespace funphase::control
