#include "dem/checkpoint.h"

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <mutex>
#include <map>
#include <sstream>
#include <stdexcept>

#include <fcntl.h>
#include <unistd.h>

namespace granflow::dem
{
namespace
{
// 2: parallel section (owned count, decomposition) after the system.
constexpr std::uint32_t format_version = 4; // 3: Domain::wedge_angle; 4: wall velocities
constexpr std::uint32_t endian_marker = 0x01020304u;

void sync_path(const std::string &path, bool directory)
{
  const int fd = ::open(path.c_str(), directory ? O_RDONLY | O_DIRECTORY : O_RDONLY);
  if (fd < 0)
    {
      if (directory)
        return; // some file systems refuse; the rename itself is still atomic
      throw CheckpointError("granflow::dem: cannot reopen " + path + " to sync it: " +
                            std::strerror(errno));
    }
  const int rc = ::fsync(fd);
  ::close(fd);
  if (rc != 0 && !directory)
    throw CheckpointError("granflow::dem: fsync of " + path + " failed: " + std::strerror(errno));
}

std::string parent_folder(const std::string &path)
{
  const auto slash = path.find_last_of('/');
  if (slash == std::string::npos)
    return ".";
  return slash == 0 ? "/" : path.substr(0, slash);
}

void replace_atomically(const std::string &path, const std::function<void(std::ostream &)> &fill)
{
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out)
      throw CheckpointError("granflow::dem: cannot write " + tmp);
    fill(out);
    errno = 0;
    out.flush();
    out.close(); // a full disk may fail only here
    if (!out)
      {
        const std::string why = errno ? std::string(": ") + std::strerror(errno) : std::string();
        std::remove(tmp.c_str()); // a part-written temporary is no file of the run
        throw CheckpointError("granflow::dem: writing " + tmp + " failed" + why +
                              " (is the disk full?); " + path + " is left as it was");
      }
  }
  sync_path(tmp, false);
  if (std::rename(tmp.c_str(), path.c_str()) != 0)
    throw CheckpointError("granflow::dem: cannot rename " + tmp + " to " + path + ": " +
                          std::strerror(errno));
  sync_path(parent_folder(path), true);
}

void write_header(BinaryWriter &w)
{
  w.tag("GFDEMCKP");
  w.value(format_version);
  w.value(endian_marker);
  const std::uint32_t sizes[6] = {sizeof(double),        sizeof(Vec3),        sizeof(PairConstants),
                                  sizeof(Domain),        sizeof(DemSettings), sizeof(VerticalTether)};
  for (auto s : sizes)
    w.value(s);
}

void read_header(BinaryReader &r)
{
  try
    {
      r.tag("GFDEMCKP");
    }
  catch (const CheckpointError &)
    {
      r.fail("not a granflow checkpoint (it does not start with GFDEMCKP)");
    }
  if (r.value<std::uint32_t>() != format_version)
    r.fail("unsupported format version");
  if (r.value<std::uint32_t>() != endian_marker)
    r.fail("written on a machine of other endianness");
  const std::uint32_t sizes[6] = {sizeof(double),        sizeof(Vec3),        sizeof(PairConstants),
                                  sizeof(Domain),        sizeof(DemSettings), sizeof(VerticalTether)};
  for (auto s : sizes)
    if (r.value<std::uint32_t>() != s)
      r.fail("written by a build with other type layouts");
}
} // namespace

std::uint64_t checkpoint_step(const std::string &path)
{
  return read_checkpoint(path).steps_done();
}

namespace
{
LaterCheckpoint later_checkpoint_policy = LaterCheckpoint::stays;
}

void set_later_checkpoint_policy(LaterCheckpoint policy)
{
  later_checkpoint_policy = policy;
}

std::string file_for_checkpoint(const std::string &path, std::uint64_t step)
{
  // Per file and process: the step of the checkpoint another run left there
  // (0: none or passed), and this run's own file beside it.
  struct Held
  {
    std::uint64_t step = 0;
    std::string beside;
  };
  static std::mutex m;
  static std::map<std::string, Held> held;
  std::lock_guard<std::mutex> lock(m);
  auto [it, first] = held.try_emplace(path);
  Held &h = it->second;
  std::error_code ec;
  if (first && std::filesystem::exists(path, ec))
    try
      {
        h.step = checkpoint_step(path);
      }
    catch (const std::exception &)
      {
        h.step = 0; // damaged: nothing a restart could continue
      }
  if (first && h.step > step && later_checkpoint_policy == LaterCheckpoint::moved_aside)
    {
      const std::string kept = path + ".step" + std::to_string(h.step);
      if (std::rename(path.c_str(), kept.c_str()) != 0)
        throw CheckpointError("granflow::dem: cannot keep the later checkpoint " + path +
                              " as " + kept + ": " + std::strerror(errno));
      std::cerr << "granflow: " << path << " held a later checkpoint (step " << h.step
                << ") of the run this one replaces: kept as " << kept << std::endl;
      h.step = 0;
    }
  if (!h.beside.empty())
    std::filesystem::remove(h.beside, ec); // superseded by the one written now
  h.beside.clear();
  if (step >= h.step)
    {
      h.step = 0;
      return path;
    }
  h.beside = path + ".step" + std::to_string(step);
  std::cerr << "granflow: " << path << " holds a later checkpoint (step " << h.step
            << ") than this run has reached (step " << step << "): it stays, this run's is "
            << h.beside << " until it passes step " << h.step << std::endl;
  return h.beside;
}

std::string checkpoint_file_to_restart(const std::string &path, unsigned int rank,
                                       unsigned int n_ranks)
{
  namespace fs = std::filesystem;
  std::error_code ec;
  unsigned int written = 0; // rank files of a parallel checkpoint
  while (fs::exists(path + ".rank" + std::to_string(written), ec))
    ++written;
  if (fs::is_directory(path, ec))
    throw std::invalid_argument("Particles/Restart from: " + path +
                                " is a folder; name the checkpoint file in it (e.g. " + path +
                                "/checkpoint.bin)");
  const bool serial = fs::exists(path, ec);
  const auto ranks = [](unsigned int n) {
    return std::to_string(n) + (n == 1 ? " rank" : " ranks");
  };
  if (!serial && written == 0)
    throw std::invalid_argument("Particles/Restart from: no checkpoint " + path + " (nor " +
                                path + ".rank0 ... of a parallel run)");
  if (n_ranks == 1 && !serial && written > 0)
    throw std::invalid_argument(
      "Particles/Restart from: " + path + " was written by a parallel run on " + ranks(written) +
      " (" + path + ".rank0 ...); restart it with mpirun -np " + std::to_string(written));
  // A parallel run writes .rank0 ... .rank<N-1>; a serial one the file
  // itself. One rank file alone is a parallel checkpoint missing the rest.
  if (n_ranks > 1 && written == 1)
    throw std::invalid_argument(
      "Particles/Restart from: only " + path + ".rank0 of a parallel checkpoint is there; the "
      "files of its other ranks (" + path + ".rank1 ...) are missing: copy them beside it, or "
      "restart from a complete checkpoint");
  if (n_ranks > 1 && written != n_ranks)
    throw std::invalid_argument(
      "Particles/Restart from: " + path + " was written " +
      (written > 0 ? "on " + ranks(written) + " (" + path + ".rank0 ... .rank" +
                       std::to_string(written - 1) + " are there; if it had more ranks, the "
                       "next files are missing)" :
                     std::string("on one rank (no .rank<R> files)")) +
      ", this run has " + ranks(n_ranks) + "; restart a checkpoint on as many ranks as wrote it" +
      (written == 0 ? " (without mpirun)" : ""));
  return checkpoint_path_for(path, rank, n_ranks);
}

void write_checkpoint(const std::string &path, const DemSystem &system,
                      const CheckpointWriter &payload)
{
  // Serialise into memory first: a failing payload writer must not leave a
  // half-written temporary behind either.
  std::ostringstream buffer(std::ios::binary);
  {
    BinaryWriter w(buffer);
    write_header(w);
    system.save(w);
    w.tag("PAYLOAD ");
    if (payload)
      {
        std::ostringstream blob(std::ios::binary);
        BinaryWriter pw(blob);
        payload(pw);
        w.value<std::uint8_t>(1);
        w.string(blob.str());
      }
    else
      w.value<std::uint8_t>(0);
    w.checksum();
  }
  const std::string bytes = buffer.str();
  replace_atomically(file_for_checkpoint(path, system.steps_done()),
                     [&](std::ostream &out) { out.write(bytes.data(), bytes.size()); });
}

DemSystem read_checkpoint(const std::string &path, const CheckpointReader &payload,
                          bool *has_payload)
{
  std::ifstream in(path, std::ios::binary);
  if (!in)
    throw CheckpointError("granflow::dem: cannot read checkpoint " + path);
  BinaryReader r(in, path);
  read_header(r);
  DemSystem system = DemSystem::load(r);
  r.tag("PAYLOAD ");
  const bool has = r.value<std::uint8_t>() != 0;
  std::string blob;
  if (has)
    blob = [&] {
      const auto n = r.value<std::uint64_t>();
      if (n > (1ull << 33))
        r.fail("implausible payload size");
      std::string s(n, '\0');
      if (n > 0)
        r.bytes(s.data(), n);
      return s;
    }();
  r.checksum();
  if (has_payload)
    *has_payload = has;
  if (has && payload)
    {
      std::istringstream pin(blob, std::ios::binary);
      BinaryReader pr(pin, path + " (payload)");
      payload(pr);
    }
  return system;
}

std::string checkpoint_path_for(const std::string &path, unsigned int rank, unsigned int n_ranks)
{
  return n_ranks > 1 ? path + ".rank" + std::to_string(rank) : path;
}

std::string checkpoint_path_for(const std::string &path, const DemSystem &system)
{
  const ParticleExchange *ex = system.exchange();
  return ex ? checkpoint_path_for(path, ex->rank(), ex->n_ranks()) : path;
}

void write_file_atomically(const std::string &path, const std::string &text)
{
  replace_atomically(path, [&](std::ostream &out) { out << text; });
}

// Rows are in step order, and a line cut short by the interruption has
// fewer fields: reading stops there.
bool continue_csv(const std::string &path, std::uint64_t upto, std::ofstream &out)
{
  std::ifstream in(path);
  std::string   header, line, kept;
  if (!in || !std::getline(in, header))
    return false;
  const auto fields = std::count(header.begin(), header.end(), ',');
  kept              = header + '\n';
  while (std::getline(in, line))
    {
      if (std::count(line.begin(), line.end(), ',') != fields || line.back() == ',')
        break;
      std::uint64_t step = 0;
      try
        {
          step = std::stoull(line.substr(0, line.find(',')));
        }
      catch (const std::exception &)
        {
          break;
        }
      if (step >= upto)
        break;
      kept += line + '\n';
    }
  in.close();
  write_file_atomically(path, kept);
  out.open(path, std::ios::app);
  if (!out)
    throw std::runtime_error("granflow::dem: cannot continue " + path);
  return true;
}

} // namespace granflow::dem
