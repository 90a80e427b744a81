// Basic value types shared by every part of surftex.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <vector>

namespace surftex {

/// A point or direction in 3-D (double precision: geometry is built once, signals are float).
struct Vec3 {
  double x = 0, y = 0, z = 0;

  constexpr Vec3() = default;
  constexpr Vec3(double x_, double y_, double z_) : x(x_), y(y_), z(z_) {}

  constexpr Vec3 operator+(const Vec3& o) const { return {x + o.x, y + o.y, z + o.z}; }
  constexpr Vec3 operator-(const Vec3& o) const { return {x - o.x, y - o.y, z - o.z}; }
  constexpr Vec3 operator*(double s) const { return {x * s, y * s, z * s}; }
  constexpr Vec3 operator/(double s) const { return {x / s, y / s, z / s}; }
  constexpr Vec3 operator-() const { return {-x, -y, -z}; }
  Vec3& operator+=(const Vec3& o) { x += o.x; y += o.y; z += o.z; return *this; }
  Vec3& operator-=(const Vec3& o) { x -= o.x; y -= o.y; z -= o.z; return *this; }
  Vec3& operator*=(double s) { x *= s; y *= s; z *= s; return *this; }
  constexpr bool operator==(const Vec3& o) const = default;
  double operator[](int i) const { return i == 0 ? x : (i == 1 ? y : z); }
};

inline constexpr Vec3 operator*(double s, const Vec3& v) { return v * s; }
inline constexpr double dot(const Vec3& a, const Vec3& b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
inline constexpr Vec3 cross(const Vec3& a, const Vec3& b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
inline double norm(const Vec3& v) { return std::sqrt(dot(v, v)); }
inline double distance(const Vec3& a, const Vec3& b) { return norm(a - b); }
inline Vec3 normalized(const Vec3& v) {
  const double n = norm(v);
  return n > 0 ? v / n : Vec3{};
}

/// One colour sample, linear in the image's own encoding, channels in [0, 1].
using RGB = std::array<float, 3>;

/// A signal with one RGB value per face of one triangulation (one level of a hierarchy).
using FaceSignal = std::vector<RGB>;

/// 8-bit colours (a PLY's face colours, MeshData::face_colours) as a FaceSignal: code / 255.
inline FaceSignal face_signal_from_8bit(const std::vector<std::array<std::uint8_t, 3>>& colours) {
  FaceSignal s(colours.size());
  for (std::size_t f = 0; f < colours.size(); ++f)
    for (int c = 0; c < 3; ++c) s[f][c] = colours[f][c] / 255.f;
  return s;
}

}  // namespace surftex
