// Checkpoint files of a DPM run: the full DemSystem state (DemSystem::save)
// plus an optional opaque payload (the intruder measurements' accumulators),
// behind a header that records the format version, endianness and type sizes
// and followed by a checksum.
//
// Writing is atomic: the file is written to PATH.tmp, flushed to disk
// (fsync), renamed over PATH (rename(2) replaces atomically) and the folder
// is synced. A crash or a blow-up at any moment leaves either the previous
// complete checkpoint or the new complete one at PATH, never a mixture;
// readers refuse truncated or damaged files (CheckpointError).
#ifndef GRANFLOW_DEM_CHECKPOINT_H
#define GRANFLOW_DEM_CHECKPOINT_H

#include "dem/binary_io.h"
#include "dem/dem_system.h"

#include <functional>
#include <fstream>
#include <string>

namespace granflow::dem
{
using CheckpointWriter = std::function<void(BinaryWriter &)>;
using CheckpointReader = std::function<void(BinaryReader &)>;

/// Writes `system` (and `payload`, if given) to `path` atomically.
void write_checkpoint(const std::string &path, const DemSystem &system,
                      const CheckpointWriter &payload = {});

/// Reads a checkpoint. `payload` is called with the payload section if the
/// file has one; a payload without a reader is skipped. `has_payload`, if
/// given, tells whether the file carried one.
DemSystem read_checkpoint(const std::string &path, const CheckpointReader &payload = {},
                          bool *has_payload = nullptr);

/// The file of this rank: `path` itself on one rank (no exchange), else
/// PATH.rank<R>. A parallel run writes one file per rank (DemSystem::save of
/// its owned particles, ghosts, list and springs, plus the decomposition);
/// a restart needs the same number of ranks.
std::string checkpoint_path_for(const std::string &path, const DemSystem &system);
std::string checkpoint_path_for(const std::string &path, unsigned int rank, unsigned int n_ranks);

/// The file this rank restarts from (checkpoint_path_for), checked first:
/// a checkpoint written on another number of ranks than `n_ranks`, or none
/// at all, is an std::invalid_argument that says how many ranks wrote it.
/// Every rank finds the same (it looks at every rank's file).
std::string checkpoint_file_to_restart(const std::string &path, unsigned int rank,
                                       unsigned int n_ranks);

/// The step of the checkpoint at `path` (reads it whole).
std::uint64_t checkpoint_step(const std::string &path);

/// The file write_checkpoint writes the state of `step` to: `path`, unless
/// `path` holds a later step that this process did not write (a run into
/// the folder of a longer one, e.g. the same command again after the first
/// was killed): that checkpoint is the hours of a run and stays, and this
/// run's goes to PATH.step<N> (a message says so; each replaces the last)
/// until the run passes the step of the one at `path`.
std::string file_for_checkpoint(const std::string &path, std::uint64_t step);

/// What file_for_checkpoint does with a later checkpoint at the path: it
/// stays there (the default: a folder whose run was killed, whose command is
/// run again), or, when the run replaces the folder's results on purpose
/// (granflow --overwrite), it is moved aside to PATH.step<N> before the
/// first write, so that the folder's checkpoint is this run's.
enum class LaterCheckpoint
{
  stays,
  moved_aside
};
void set_later_checkpoint_policy(LaterCheckpoint policy);

/// Writes `text` to `path` atomically (tmp + fsync + rename), for result
/// files rewritten during a run.
void write_file_atomically(const std::string &path, const std::string &text);

/// A restart continues a CSV output of the interrupted run: keeps the
/// header and the rows before step `upto` (the first column; a line cut
/// short by the interruption ends the kept rows), rewrites the file with
/// them and opens `out` on it for appending. False if there is no such
/// file: then the caller writes it anew.
bool continue_csv(const std::string &path, std::uint64_t upto, std::ofstream &out);
} // namespace granflow::dem

#endif
