// Simulation box and flat walls.
#ifndef GRANFLOW_DEM_DOMAIN_H
#define GRANFLOW_DEM_DOMAIN_H

#include "dem/contact_law.h"
#include "dem/vec3.h"

#include <array>
#include <cmath>
#include <cstdint>

namespace granflow::dem
{
/// Turns a vector about the z axis by the angle with cosine c and sine s.
inline Vec3 rotate_about_z(const Vec3 &a, double c, double s)
{
  return {c * a.x - s * a.y, s * a.x + c * a.y, a.z};
}

/// Axis-aligned box; each direction periodic or open. Open directions have no
/// implied wall: walls are separate objects. In open directions lo/hi are only
/// informative (the contact grid follows the particles).
///
/// Optionally a periodic wedge instead (wedge_angle > 0): rotational
/// periodicity about the z axis through x = y = 0. Particles live at azimuths
/// 0 <= theta < wedge_angle; one that leaves through a side re-enters through
/// the other, turned by the wedge angle with its velocities (a wedge of a
/// ring, the split-bottom cell). x and y must then be open; the images across
/// the sides are ghosts made by WedgeExchange (wedge_exchange.h), not shifts
/// of the neighbour list.
struct Domain
{
  Vec3 lo, hi;
  std::array<bool, 3> periodic{{false, false, false}};
  /// Explicit padding, always zero: checkpoints write this struct as bytes
  /// and must not depend on indeterminate padding (byte-identical restarts).
  std::array<std::uint8_t, 5> padding_{};
  double wedge_angle = 0.0;

  bool is_wedge() const { return wedge_angle > 0.0; }

  /// Whole wedge angles by which x must be turned (negative: clockwise) to
  /// bring it into [0, wedge_angle); 0 without a wedge.
  int wedge_turns(const Vec3 &x) const
  {
    if (!is_wedge())
      return 0;
    const double theta = std::atan2(x.y, x.x);
    int k = -static_cast<int>(std::floor(theta / wedge_angle));
    // atan2 is in (-pi, pi]: a wedge through theta = pi is handled by the
    // floor; rounding right at a side is settled by the sign test below.
    const double turned = theta + k * wedge_angle;
    if (turned >= wedge_angle)
      --k;
    else if (turned < 0.0)
      ++k;
    return k;
  }

  /// Turns x, v and omega by `turns` wedge angles about the z axis.
  void turn(Vec3 &x, Vec3 &v, Vec3 &w, int turns) const
  {
    const double a = turns * wedge_angle, c = std::cos(a), s = std::sin(a);
    x = rotate_about_z(x, c, s);
    v = rotate_about_z(v, c, s);
    w = rotate_about_z(w, c, s);
  }

  double length(int d) const { return hi[d] - lo[d]; }

  /// Maps a position into [lo, hi) along every periodic direction.
  void wrap(Vec3 &x) const
  {
    for (int d = 0; d < 3; ++d)
      if (periodic[d])
        {
          const double L = length(d);
          double &c = x[d];
          if (c < lo[d] || c >= hi[d])
            {
              c -= L * std::floor((c - lo[d]) / L);
              if (c >= hi[d]) // rounding of values just below lo
                c -= L;
              if (c < lo[d])
                c = lo[d];
            }
        }
  }
};

/// Infinite flat frictional wall through `point` with unit `normal` pointing
/// into the region where the particles live. It acts on non-fixed particles
/// with the same contact law as a particle of radius 0 and infinite mass at
/// rest; its constants are given directly (the peer inputs use the flow-flow
/// pair constants, see chute.h).
struct PlaneWall
{
  Vec3 point;
  Vec3 normal{0.0, 0.0, 1.0};
  PairConstants constants;
};
} // namespace granflow::dem

#endif
