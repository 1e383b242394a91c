#include "output_folder.h"

#include "scene_input.h"

#include "dem/checkpoint.h"
#include "dem/output_check.h"

#include <algorithm>
#include <vector>
#include <cerrno>
#include <csignal>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

namespace granflow
{
  namespace fs = std::filesystem;

  namespace
  {
    OutputFolder *current_folder = nullptr;

    // SIGINT / SIGTERM: say what is left and release the folder, then die
    // of the signal as before. Only async-signal-safe calls (write, unlink).
    char interrupted_lock[4096] = {0};
    char interrupted_note[4600] = {0};
    void on_interrupt(int sig)
    {
      if (interrupted_note[0])
        {
          const ssize_t ignored = ::write(2, interrupted_note, std::strlen(interrupted_note));
          (void)ignored;
        }
      if (interrupted_lock[0])
        ::unlink(interrupted_lock);
      std::signal(sig, SIG_DFL);
      std::raise(sig);
    }

    void release_on_interrupt(const std::string &dir, const std::string &lock)
    {
      if (lock.size() + 1 > sizeof(interrupted_lock))
        return;
      std::strcpy(interrupted_lock, lock.c_str());
      const std::string note = "\ngranflow: interrupted; the results in " + dir +
                               " are incomplete (no run_complete); a rerun of the same "
                               "command (DPM: from its checkpoint) takes the folder again\n";
      if (note.size() + 1 <= sizeof(interrupted_note))
        std::strcpy(interrupted_note, note.c_str());
      std::signal(SIGINT, on_interrupt);
      std::signal(SIGTERM, on_interrupt);
    }

    std::string read_all(const std::string &path)
    {
      std::ifstream in(path);
      std::ostringstream s;
      s << in.rdbuf();
      return s.str();
    }

    /// The pid a lock file names (0 if none).
    long pid_in(const std::string &text)
    {
      std::istringstream s(text);
      std::string word;
      long pid = 0;
      while (s >> word)
        if (word == "pid" && s >> pid)
          return pid;
      return 0;
    }

    /// Takes the lock file `path` of `what` (an output folder, or a file a
    /// run writes outside its folder); returns its descriptor, or throws an
    /// InputError naming the run that holds it and `way_out`. Locked with
    /// flock, which the kernel releases when its process ends: a lock file
    /// left by a killed run does not lock.
    int take_lock_file(const std::string &path, const std::string &what,
                       const std::string &writable_hint, const std::string &way_out)
    {
      for (int attempt = 0; attempt < 10; ++attempt)
        {
          const int fd = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
          if (fd < 0)
            throw OutputError("cannot create the lock file " + path + ": " + std::strerror(errno) +
                              " (" + writable_hint + ")");
          const std::string before = read_all(path);
          if (::flock(fd, LOCK_EX | LOCK_NB) != 0)
            {
              ::close(fd);
              const long pid = pid_in(read_all(path));
              throw InputError(what + " is in use by another granflow run" +
                               (pid ? " (process " + std::to_string(pid) + ")" : std::string()) +
                               ", which holds its lock file " + path + "; " + way_out);
            }
          // The file may have been removed by the run that released it just
          // now: then lock the new one.
          struct stat held, named;
          if (::fstat(fd, &held) != 0 || ::stat(path.c_str(), &named) != 0 ||
              held.st_ino != named.st_ino || held.st_dev != named.st_dev)
            {
              ::close(fd);
              continue;
            }
          if (const long pid = pid_in(before); pid > 0)
            std::cerr << "granflow: taking over the stale lock " << path << " of process " << pid
                      << (::kill(static_cast<pid_t>(pid), 0) != 0 && errno == ESRCH ?
                            " (no longer running)" :
                            " (it holds the lock no more)")
                      << std::endl;
          char host[256] = "";
          ::gethostname(host, sizeof(host) - 1);
          const std::string text =
            "granflow pid " + std::to_string(::getpid()) + " host " + host + "\n";
          if (::ftruncate(fd, 0) != 0 || ::pwrite(fd, text.data(), text.size(), 0) < 0)
            {
              ::close(fd);
              throw OutputError("cannot write the lock file " + path + ": " +
                                std::strerror(errno));
            }
          return fd;
        }
      throw InputError("cannot lock " + what + " (its lock file " + path + " keeps changing)");
    }

    /// The lock of output folder `dir`.
    int take_lock(const std::string &dir)
    {
      return take_lock_file(dir + "/" + OutputFolder::lock_name, "output folder " + dir,
                            "is Output/Directory " + dir + " writable?",
                            "wait for that run to end or set Output/Directory to another "
                            "folder");
    }

    std::string now_utc()
    {
      const std::time_t t = std::time(nullptr);
      char buffer[32];
      std::strftime(buffer, sizeof buffer, "%Y-%m-%d %H:%M:%S UTC", std::gmtime(&t));
      return buffer;
    }
  } // namespace

  void throw_on_all_ranks(const std::string &message, MPI_Comm comm)
  {
    int n_ranks = 1;
    MPI_Comm_size(comm, &n_ranks);
    std::string m = message;
    if (n_ranks > 1)
      {
        unsigned long n = m.size();
        MPI_Bcast(&n, 1, MPI_UNSIGNED_LONG, 0, comm);
        m.resize(n);
        if (n > 0)
          MPI_Bcast(m.data(), static_cast<int>(n), MPI_CHAR, 0, comm);
      }
    if (!m.empty())
      throw InputError(m);
  }

  void throw_if_any_rank(const std::string &message, MPI_Comm comm)
  {
    int rank = 0, n_ranks = 1;
    MPI_Comm_rank(comm, &rank);
    MPI_Comm_size(comm, &n_ranks);
    if (n_ranks == 1)
      return throw_on_all_ranks(message, comm);
    int mine = message.empty() ? n_ranks : rank, first = n_ranks;
    MPI_Allreduce(&mine, &first, 1, MPI_INT, MPI_MIN, comm);
    if (first == n_ranks)
      return;
    std::string m = message;
    unsigned long n = m.size();
    MPI_Bcast(&n, 1, MPI_UNSIGNED_LONG, first, comm);
    m.resize(n);
    MPI_Bcast(m.data(), static_cast<int>(n), MPI_CHAR, first, comm);
    throw InputError(m);
  }

  bool file_is_in_folder(const std::string &file, const std::string &dir)
  {
    std::error_code ea, eb;
    const fs::path a = fs::weakly_canonical(fs::absolute(fs::path(file).parent_path()), ea);
    const fs::path b = fs::weakly_canonical(fs::absolute(dir), eb);
    return !ea && !eb && a == b;
  }

  OutputFolder::OutputFolder(const std::string &dir, MPI_Comm comm, bool overwrite,
                             bool continues, std::string record)
    : dir_(dir), comm_(comm), overwrite_(overwrite), continues_(continues),
      record_(std::move(record))
  {
    int rank = 0;
    MPI_Comm_rank(comm, &rank);
    root_ = rank == 0;
    std::string error;
    if (root_)
      try
        {
          if (dir_.empty())
            throw InputError("Output/Directory is empty: set it to the folder of the results");
          std::error_code ec;
          fs::create_directories(dir_, ec);
          if (ec || !fs::is_directory(dir_))
            throw OutputError("cannot create Output/Directory " + dir_ +
                              (ec ? ": " + ec.message() : std::string(": not a folder")));
          lock_fd_ = take_lock(dir_);
          release_on_interrupt(dir_, dir_ + "/" + lock_name);
          const std::string marker = dir_ + "/" + complete_marker;
          if (fs::exists(marker) && !overwrite && !continues)
            throw InputError(
              "output folder " + dir_ + " holds a finished run (" + marker + ", " +
              [&] {
                std::string t = read_all(marker);
                while (!t.empty() && (t.back() == '\n' || t.back() == ' '))
                  t.pop_back();
                return t;
              }() +
              "); its results would be overwritten. Set Output/Directory to another folder, "
              "run with --overwrite to replace them, or (DPM scenes) continue the run with "
              "Particles/Restart from = its checkpoint in that folder");
        }
      catch (const std::exception &e)
        {
          error = e.what();
        }
    if (!error.empty() && lock_fd_ >= 0)
      {
        // Ours (a refusal after the lock was taken): gone with the run, so
        // that the next run does not take it for a killed one's.
        std::error_code ec;
        fs::remove(dir_ + "/" + lock_name, ec);
        ::close(lock_fd_);
        lock_fd_ = -1;
      }
    throw_on_all_ranks(error, comm_);
    current_folder = this;
  }

  void OutputFolder::check_file_outside(const std::string &entry, const std::string &path)
  {
    std::error_code ea, eb, ee;
    const fs::path file = fs::weakly_canonical(fs::absolute(path), ea);
    const fs::path dir  = fs::weakly_canonical(fs::absolute(dir_), eb);
    if (ea || eb)
      return;
    // Inside the folder (or below it) the folder's own protection applies.
    const auto mismatch = std::mismatch(dir.begin(), dir.end(), file.begin(), file.end());
    if (mismatch.first == dir.end())
      return;
    // Outside it, two runs could write the same file at once (neither
    // finds it at the start): the file gets a lock of its own, held for
    // the run (rank 0 writes the run's files).
    // Collective, like every caller: rank 0's refusal is every rank's.
    const std::string lock = file.string() + ".granflow.lock";
    std::string       refusal;
    if (root_ && std::none_of(outside_locks_.begin(), outside_locks_.end(),
                              [&](const auto &held) { return held.second == lock; }))
      try
        {
          outside_locks_.emplace_back(
            take_lock_file(lock, entry + " = " + path, "is the folder of " + path + " writable?",
                           "wait for that run to end or choose another file"),
            lock);
        }
      catch (const std::exception &e)
        {
          refusal = e.what();
        }
    throw_on_all_ranks(refusal, comm_);
    if (overwrite_ || !fs::exists(file, ee))
      return;
    // A link inside the folder to a file outside it: say so, the path shown
    // is inside.
    std::error_code el;
    if (fs::is_symlink(path, el))
      throw InputError(entry + " = " + path + " is a symbolic link to " + file.string() +
                       ", outside Output/Directory " + dir_ +
                       ", which exists already: granflow does not replace a file that may be "
                       "another run's result. Remove the link, choose another file, or run with "
                       "--overwrite to replace it");
    throw InputError(entry + " = " + path + " lies outside Output/Directory " + dir_ +
                     " and exists already: granflow does not replace a file that may be "
                     "another run's result. Choose a new file or one inside Output/Directory, "
                     "or run with --overwrite to replace it");
  }

  void check_output_file_outside_folder(const std::string &entry, const std::string &path)
  {
    if (current_folder)
      current_folder->check_file_outside(entry, path);
  }

  OutputFolder::~OutputFolder()
  {
    if (current_folder == this)
      current_folder = nullptr;
    for (const auto &[fd, path] : outside_locks_)
      {
        std::error_code ec;
        fs::remove(path, ec); // still held: nobody locks it meanwhile
        ::close(fd);
      }
    if (lock_fd_ >= 0)
      {
        std::signal(SIGINT, SIG_DFL);
        std::signal(SIGTERM, SIG_DFL);
        interrupted_lock[0] = interrupted_note[0] = 0;
        std::error_code ec;
        fs::remove(dir_ + "/" + lock_name, ec); // still held: nobody locks it meanwhile
        ::close(lock_fd_);
      }
  }

  void OutputFolder::accept_inputs()
  {
    if (accepted_)
      return;
    accepted_ = true;
    std::string error;
    if (root_)
      try
        {
          std::error_code ec;
          const std::string record = dir_ + "/parameters.prm",
                            marker = dir_ + "/" + complete_marker;
          if ((had_record_ = fs::exists(record, ec)))
            old_record_ = read_all(record);
          if ((had_marker_ = fs::exists(marker, ec)))
            old_marker_ = read_all(marker);
          if (had_marker_ && overwrite_ && !continues_)
            move_previous_run();
          fs::remove(marker, ec);
          // Whole or not at all: a record cut short would repeat another run.
          dem::write_file_atomically(dir_ + "/parameters.prm", record_);
        }
      catch (const std::exception &e)
        {
          error = e.what();
        }
    throw_on_all_ranks(error, comm_);
  }

  namespace
  {
    /// The entries of `dir` (files, or the subfolders holding them) that the
    /// run's record names (its inputs: a data file or a state kept from an
    /// earlier run in the same folder).
    std::vector<fs::path> files_named_in(const std::string &record, const fs::path &dir)
    {
      std::vector<fs::path> named;
      std::istringstream    in(record);
      for (std::string line; std::getline(in, line);)
        {
          const auto eq = line.find('=');
          if (line.find("set ") == std::string::npos || eq == std::string::npos)
            continue;
          std::string value = line.substr(eq + 1);
          value             = value.substr(0, value.find('#'));
          value.erase(0, value.find_first_not_of(" \t"));
          value.erase(value.find_last_not_of(" \t\r") + 1);
          std::error_code ec;
          if (value.empty() || !fs::path(value).is_absolute() || !fs::exists(value, ec))
            continue;
          // The entry of `dir` that holds the file (itself, or a subfolder).
          const fs::path file = fs::weakly_canonical(value, ec);
          const fs::path relative = file.lexically_relative(dir);
          if (!ec && !relative.empty() && *relative.begin() != ".." && *relative.begin() != ".")
            named.push_back(dir / *relative.begin());
        }
      return named;
    }

    /// The entries of `dir` that belong to the run that wrote them: all but
    /// the lock, previous_run/ and the new run's inputs.
    std::vector<fs::path> run_entries(const fs::path &dir, const std::string &record)
    {
      const std::vector<fs::path> inputs = files_named_in(record, dir);
      std::vector<fs::path>       entries;
      for (const auto &entry : fs::directory_iterator(dir))
        {
          const fs::path name = entry.path().filename();
          if (name != OutputFolder::lock_name && name != OutputFolder::previous_name &&
              std::find(inputs.begin(), inputs.end(), entry.path()) == inputs.end())
            entries.push_back(entry.path());
        }
      return entries;
    }
  } // namespace

  void OutputFolder::move_previous_run()
  {
    // --overwrite replaces a finished run: its files go to previous_run/
    // (one generation: an older previous_run goes), so that no file of it
    // stays beside the new results, and a new run that is interrupted
    // leaves the finished one whole in previous_run/, its run_complete
    // with it. Files the new run reads (named in its record) stay.
    const fs::path dir = fs::weakly_canonical(fs::absolute(dir_));
    const fs::path previous = dir / previous_name;
    fs::remove_all(previous);
    fs::create_directory(previous);
    const std::vector<fs::path> moved = run_entries(dir, record_);
    for (const auto &entry : moved)
      fs::rename(entry, previous / entry.filename());
    moved_previous_ = true;
    std::cerr << "granflow: --overwrite: the finished run's " << moved.size() << " files moved to "
              << previous.string() << "/ (an earlier one there is replaced)" << std::endl;
  }

  void OutputFolder::mark_complete()
  {
    accept_inputs();
    std::string error;
    if (root_)
      try
        {
          dem::write_file_atomically(dir_ + "/" + complete_marker,
                                     "finished " + now_utc() + "\n");
        }
      catch (const std::exception &e)
        {
          error = e.what();
        }
    throw_on_all_ranks(error, comm_);
  }

  void OutputFolder::restore_previous_record() noexcept
  {
    if (!root_ || !accepted_)
      return;
    try
      {
        std::error_code ec;
        if (moved_previous_)
          {
            // The refused run's files go (not its inputs); the finished run
            // comes back.
            const fs::path dir = fs::weakly_canonical(fs::absolute(dir_));
            const fs::path previous = dir / previous_name;
            for (const auto &entry : run_entries(dir, record_))
              fs::remove_all(entry);
            for (const auto &entry : fs::directory_iterator(previous))
              {
                const fs::path target = dir / entry.path().filename();
                fs::remove_all(target);
                fs::rename(entry.path(), target);
              }
            fs::remove_all(previous);
            return;
          }
        if (had_record_)
          dem::write_file_atomically(dir_ + "/parameters.prm", old_record_);
        else
          fs::remove(dir_ + "/parameters.prm", ec);
        if (had_marker_)
          dem::write_file_atomically(dir_ + "/" + complete_marker, old_marker_);
      }
    catch (const std::exception &e)
      {
        std::cerr << "granflow: could not restore " << dir_ << "/parameters.prm: " << e.what()
                  << std::endl;
      }
  }

  void inputs_checked()
  {
    if (current_folder)
      current_folder->accept_inputs();
  }
} // namespace granflow
