// Checkpoint file format (version 3), written and read by Simulation::SaveCheckpoint /
// LoadCheckpoint through SnapshotCodec (snapshot.cc).
//
//   offset 0   8 bytes   magic "TRIAXCKP"
//          8   u32       format version (3; 2 was one flat payload, 1 lacked
//                        TimeStepInfo::dt_crit_packing_s; both are refused: a job whose
//                        checkpoint is refused restarts from the start)
//         12   u32       byte-order mark 0x01020304 as written by the host (little-endian here)
//         16   u64       payload length L
//         24   L bytes   payload: six sections, one per piece of the engine (setup, templates,
//                        bodies, walls, neighbour list, clock), each u32 tag, u32 version,
//                        u64 length, bytes (snapshot.cc); inside, scalars as raw host
//                        doubles/ints, vectors as u64 count + elements
//       24+L   u64       FNV-1a 64-bit hash of the payload
//
// Everything needed for a bit-identical continuation is in the payload: options, material,
// templates (their computed mass properties, not recomputed), bodies, per-body draws, sphere
// reference positions of the last neighbour build, walls, both pair lists with their
// histories, time step, time, step count, energy accounts and the Rng state. Derived arrays
// (member-sphere positions, angular velocities) are recomputed by the same code, so they are
// identical too. A file with another magic, version, byte order, length or hash is refused
// with DataLoss naming the mismatch.
#pragma once

#include <cstdint>
#include <string>

namespace triax::dem {

inline constexpr char kCheckpointMagic[8] = {'T', 'R', 'I', 'A', 'X', 'C', 'K', 'P'};
inline constexpr uint32_t kCheckpointVersion = 3;

// FNV-1a 64 of a byte string.
uint64_t Fnv1a64(const std::string& bytes, size_t begin, size_t end);

}  // namespace triax::dem
