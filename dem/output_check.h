// A result file that is written whole but not through a temporary (a CSV, a
// VTU) is only known to be on disk once its stream is flushed and closed
// without error: a full disk or a lost file system fails there, not at the
// first write. close_checked() closes it and names the file if it failed;
// every output stream of granflow ends with it.
#ifndef GRANFLOW_DEM_OUTPUT_CHECK_H
#define GRANFLOW_DEM_OUTPUT_CHECK_H

#include <cerrno>
#include <cstring>
#include <fstream>
#include <stdexcept>
#include <string>

namespace granflow
{
/// An output file could not be opened or written; the message names it.
class OutputError : public std::runtime_error
{
public:
  using std::runtime_error::runtime_error;
};

/// Throws OutputError naming `path` if `out` could not be opened.
inline void check_opened(const std::ofstream &out, const std::string &path)
{
  if (!out.is_open() || !out)
    throw OutputError("cannot write " + path + (errno ? std::string(": ") + std::strerror(errno) : "") +
                      " (is its folder there and writable?)");
}

/// Flushes and closes `out` (if open) and throws OutputError naming `path`
/// if any write failed (e.g. the disk is full).
inline void close_checked(std::ofstream &out, const std::string &path)
{
  errno = 0;
  bool ok = static_cast<bool>(out);
  if (out.is_open())
    {
      out.flush();
      ok = ok && static_cast<bool>(out);
      out.close();
      ok = ok && !out.fail();
    }
  if (!ok)
    throw OutputError("writing " + path + " failed" +
                      (errno ? std::string(": ") + std::strerror(errno) : std::string()) +
                      " (is the disk full?); the file is incomplete");
}

/// Flushes a stream that stays open (a time series appended to during the
/// run) and throws OutputError naming `path` if a write failed.
inline void flush_checked(std::ofstream &out, const std::string &path)
{
  if (!out.is_open())
    return;
  errno = 0;
  out.flush();
  if (!out)
    throw OutputError("writing " + path + " failed" +
                      (errno ? std::string(": ") + std::strerror(errno) : std::string()) +
                      " (is the disk full?)");
}
} // namespace granflow

#endif
