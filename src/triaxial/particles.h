// Particle snapshots (sampling.snapshot_strain_interval): the spheres, the walls' box and the
// contact network with normal forces, at the step of a sample, as a v1::ParticleSnapshot.
//
// Size: per sphere 3 + 1 floats and its clump's tag (a varint), per clump 3 floats and a
// contact count, per touching contact two sphere indices (varints) and a float. A dense
// packing holds ~3.5 touching contacts per sphere (sphere pairs counted once, walls
// included): ~1.1 MB of protobuf at N = 7,500 clumps (30,000 spheres); the store keeps it
// zlib-compressed (~0.9 MB; docs in server/store/schema.md).
//
// Reading the engine only, a snapshot never changes the trajectory.
//
// Thread safety: pure function of a Simulation the caller owns.
#pragma once

#include "dem/simulation.h"
#include "triax/v1/triax.pb.h"

namespace triax::protocol {

// The snapshot of the current state; `at` is the sample taken at this step (seq, phase,
// step, time, eps_ax are copied from it). REQUIRES: the six-wall box of sample.h.
v1::ParticleSnapshot TakeParticleSnapshot(const dem::Simulation& sim, const v1::Sample& at,
                                          v1::SnapshotKind kind);

}  // namespace triax::protocol
