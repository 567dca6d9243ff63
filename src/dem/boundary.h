// Boundaries the protocol talks to, instead of wall indices.
//
// BoxBoundary: an axis-aligned box of six plane walls (walls.h), face (axis, side) with its
// normal pointing into the sample. It answers what a stress-controlled protocol asks — box
// lengths, face forces and stresses, each face's one-step stiffness — and takes what it
// commands: a face's inward speed, or the speed a proportional servo gives for a target
// stress. The walls themselves stay in Simulation (the pair loop evaluates them like any
// other plane); the box is a view over six of them, made by Simulation::AddBox.
//
// Thread safety: a view; use from the thread that drives the Simulation.
#pragma once

#include <algorithm>
#include <vector>

#include "core/math.h"
#include "dem/walls.h"

namespace triax::dem {

enum class Side : int { kLo = 0, kHi = 1 };

class BoxBoundary {
 public:
  BoxBoundary() = default;
  BoxBoundary(std::vector<Wall>* walls, int first_wall) : walls_(walls), first_(first_wall) {}
  bool valid() const { return walls_ != nullptr; }

  // Edge lengths [m] (hi face minus lo face along each axis).
  Vec3 Lengths() const {
    Vec3 l;
    for (int a = 0; a < 3; ++a)
      l[a] = face(a, Side::kHi).point_m[a] - face(a, Side::kLo).point_m[a];
    return l;
  }
  double Position(int axis, Side side) const { return face(axis, side).point_m[axis]; }
  // Area [m^2] of the faces normal to `axis`, from the current lengths.
  static double FaceArea(const Vec3& lengths, int axis) {
    return lengths[(axis + 1) % 3] * lengths[(axis + 2) % 3];
  }
  // Force the particles push the face outwards with [N].
  double NormalForce(int axis, Side side) const { return face(axis, side).NormalForce(); }
  // Mean stress on the two faces of each axis [Pa].
  Vec3 Stresses() const {
    const Vec3 l = Lengths();
    Vec3 s;
    for (int a = 0; a < 3; ++a)
      s[a] = 0.5 * (NormalForce(a, Side::kLo) + NormalForce(a, Side::kHi)) / FaceArea(l, a);
    return s;
  }
  // The face's one-step force response to its own displacement [N/m] (walls.h).
  double Stiffness(int axis, Side side) const { return face(axis, side).stiffness_n_per_m; }
  int Contacts(int axis, Side side) const { return face(axis, side).contacts; }

  // F_target - F [N]: the force `target_pa` asks of the face minus what the particles push.
  double ForceError(int axis, Side side, const Vec3& lengths, double target_pa) const {
    return target_pa * FaceArea(lengths, axis) - face(axis, side).NormalForce();
  }
  // The face's current inward speed [m/s] (its velocity along its inward normal).
  double InwardSpeed(int axis, Side side) const {
    const Wall& w = face(axis, side);
    return w.velocity_m_s.dot(w.normal);
  }
  // Moves the face at `speed` [m/s] along its inward normal (negative: outwards).
  void SetInwardSpeed(int axis, Side side, double speed_m_s) {
    Wall& w = face(axis, side);
    w.velocity_m_s = w.normal * speed_m_s;
  }
  void Stop() {
    for (int i = 0; i < 6; ++i) (*walls_)[first_ + i].velocity_m_s.setZero();
  }
  // Inward speed that removes `gain` of the face's force error against `target_pa` in one step,
  // given the box lengths and dt [s]: gain (F_target - F) / (K dt), capped at +-cap [m/s];
  // a face without contacts moves in at the cap. f_err gets F_target - F [N].
  double ServoSpeed(int axis, Side side, const Vec3& lengths, double target_pa, double gain,
                    double cap, double dt, double* f_err) const {
    const Wall& w = face(axis, side);
    *f_err = ForceError(axis, side, lengths, target_pa);
    const double speed =
        w.stiffness_n_per_m > 0.0 ? gain * *f_err / (w.stiffness_n_per_m * dt) : cap;
    return std::clamp(speed, -cap, cap);
  }

  const Wall& face(int axis, Side side) const {
    return (*walls_)[first_ + 2 * axis + static_cast<int>(side)];
  }
  Wall& face(int axis, Side side) { return (*walls_)[first_ + 2 * axis + static_cast<int>(side)]; }

 private:
  std::vector<Wall>* walls_ = nullptr;
  int first_ = 0;
};

}  // namespace triax::dem
