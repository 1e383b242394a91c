// The output folder of one run (Output/Directory), guarded so that a run
// never loses or mixes up earlier results:
//  - a lock file, OUTPUT/.granflow.lock (flock, with the holder's pid), so
//    two runs cannot write into one folder; a lock left by a killed run is
//    no lock (the kernel releases a flock with its process) and is taken
//    over with a message;
//  - a folder that holds a finished run (OUTPUT/run_complete, written at the
//    end of every successful run) is refused unless the user asks to
//    overwrite it (--overwrite) or the run continues a checkpoint of that
//    folder (Particles/Restart from inside it);
//  - OUTPUT/parameters.prm, the record of the run, is written only once the
//    scene has checked its inputs (inputs_checked()): a rejected input leaves
//    the record of the results beside it as it was.
#pragma once

#include <mpi.h>

#include <string>
#include <utility>
#include <vector>

namespace granflow
{
  class OutputFolder
  {
  public:
    /// Collective. Creates `dir`, takes its lock (rank 0) and refuses a
    /// folder with a finished run unless `overwrite` or `continues` (an
    /// InputError on every rank, naming the folder and the option).
    /// `record` is the text of parameters.prm, written by accept_inputs().
    OutputFolder(const std::string &dir, MPI_Comm comm, bool overwrite, bool continues,
                 std::string record);
    /// Releases the lock (removes the lock file).
    ~OutputFolder();
    OutputFolder(const OutputFolder &) = delete;
    OutputFolder &operator=(const OutputFolder &) = delete;

    /// Collective, once (later calls do nothing): the run's inputs passed
    /// every check, it is about to write results. Removes the finished-run
    /// marker (the folder's results are being replaced) and writes
    /// parameters.prm. With --overwrite, a finished run's files are first
    /// moved to OUTPUT/previous_run/ (not the run's own inputs, nor a run
    /// that continues the folder's checkpoint).
    void accept_inputs();
    /// Collective: the run has ended well; writes OUTPUT/run_complete.
    void mark_complete();
    /// Rank 0, after accept_inputs(): a scene that checks its inputs only as
    /// it runs (the continuum ones) refused them; parameters.prm and the
    /// finished-run marker are put back as they were.
    void restore_previous_record() noexcept;

    /// Throws an InputError naming `entry` if the output file `path` lies
    /// outside this folder, exists already and --overwrite was not given
    /// (an absolute Checkpoint/File or Output/State file into another
    /// run's folder would replace its results without a word).
    /// It is also locked for the run (PATH.granflow.lock): a second run
    /// naming the same file is refused while this one runs.
    void check_file_outside(const std::string &entry, const std::string &path);

    /// The marker of a finished run, the lock file, and the folder that
    /// --overwrite moves a finished run's files into.
    static constexpr const char *complete_marker = "run_complete";
    static constexpr const char *lock_name = ".granflow.lock";
    static constexpr const char *previous_name = "previous_run";

  private:
    std::string dir_;
    MPI_Comm comm_;
    bool root_;
    bool accepted_ = false;
    bool overwrite_ = false;
    bool continues_ = false;
    bool moved_previous_ = false;
    void move_previous_run();
    int lock_fd_ = -1;
    /// Locks of files outside the folder (descriptor, lock file).
    std::vector<std::pair<int, std::string>> outside_locks_;
    std::string record_;
    /// What accept_inputs() replaced (rank 0): the old record and marker.
    bool had_record_ = false, had_marker_ = false;
    std::string old_record_, old_marker_;
  };

  /// The scene's inputs have all been checked: calls accept_inputs() of the
  /// folder of the current run (granflow.cc), if there is one. Scenes call it
  /// on every rank, after their input checks and before their first result
  /// file; granflow calls it for scenes that do not.
  void inputs_checked();

  /// OutputFolder::check_file_outside of the folder of the current run, if
  /// there is one.
  void check_output_file_outside_folder(const std::string &entry, const std::string &path);

  /// Whether `file` (a checkpoint a run restarts from) lies in folder `dir`.
  bool file_is_in_folder(const std::string &file, const std::string &dir);

  /// Collective: throws `message` as an InputError on every rank if rank 0
  /// (whose message it is) has one; rank 0 decides, the others follow.
  void throw_on_all_ranks(const std::string &message, MPI_Comm comm);

  /// Collective: if any rank has a message, every rank throws the message
  /// of the lowest such rank as an InputError (a check whose outcome may
  /// differ between ranks, e.g. each reading its own checkpoint file).
  void throw_if_any_rank(const std::string &message, MPI_Comm comm);
} // namespace granflow
