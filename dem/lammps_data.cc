#include "dem/lammps_data.h"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <numeric>
#include <sstream>
#include <stdexcept>
#include <unordered_map>

namespace granflow::dem
{
double LammpsAtom::mass() const
{
  const double pi = 3.14159265358979323846;
  return density * pi / 6.0 * diameter * diameter * diameter;
}

namespace
{
std::string strip_comment(const std::string &line)
{
  const auto p = line.find('#');
  return p == std::string::npos ? line : line.substr(0, p);
}

bool is_blank(const std::string &s)
{
  return std::all_of(s.begin(), s.end(), [](unsigned char c) { return std::isspace(c); });
}

std::string trim(const std::string &s)
{
  const auto b = s.find_first_not_of(" \t\r\n");
  if (b == std::string::npos)
    return "";
  const auto e = s.find_last_not_of(" \t\r\n");
  return s.substr(b, e - b + 1);
}

[[noreturn]] void fail(const std::string &name, std::size_t line_no, const std::string &what)
{
  throw std::runtime_error("granflow::dem: " + name + ":" + std::to_string(line_no) + ": " +
                           what);
}
} // namespace

LammpsData read_lammps_data(const std::string &path)
{
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec))
    throw std::runtime_error("granflow::dem: " + path + " is a folder, not a LAMMPS data file");
  std::ifstream in(path);
  if (!in)
    throw std::runtime_error("granflow::dem: cannot open LAMMPS data file " + path);
  return read_lammps_data(in, path);
}

LammpsData read_lammps_data(std::istream &in, const std::string &name)
{
  LammpsData data;
  std::string line;
  std::size_t line_no = 1;
  if (!std::getline(in, data.title))
    fail(name, line_no, "empty file");

  long long n_atoms = -1;
  bool have_box[3] = {false, false, false};
  std::string section;
  // Header: until the first section keyword.
  while (std::getline(in, line))
    {
      ++line_no;
      const std::string body = trim(strip_comment(line));
      if (body.empty())
        continue;
      std::istringstream s(body);
      if (body.find("xlo xhi") != std::string::npos || body.find("ylo yhi") != std::string::npos ||
          body.find("zlo zhi") != std::string::npos)
        {
          const int d = body.find("xlo") != std::string::npos ? 0 :
                        (body.find("ylo") != std::string::npos ? 1 : 2);
          double a, b;
          if (!(s >> a >> b))
            fail(name, line_no, "cannot read box bounds");
          data.lo[d] = a;
          data.hi[d] = b;
          have_box[d] = true;
        }
      else if (body.find("xy xz yz") != std::string::npos)
        fail(name, line_no, "triclinic boxes are not supported");
      else if (body.find("atom types") != std::string::npos)
        {
          if (!(s >> data.n_atom_types))
            fail(name, line_no, "cannot read number of atom types");
        }
      else if (body.find("atoms") != std::string::npos)
        {
          if (!(s >> n_atoms))
            fail(name, line_no, "cannot read number of atoms");
        }
      else if (std::isalpha(static_cast<unsigned char>(body[0])))
        {
          section = trim(line);
          break;
        }
      // other header counts (bonds, ...) are zero in a sphere file and ignored
    }
  if (n_atoms < 0)
    fail(name, line_no, "header has no 'atoms' count");
  for (int d = 0; d < 3; ++d)
    if (!have_box[d])
      fail(name, line_no, "header lacks the box bounds of direction " + std::to_string(d));

  std::unordered_map<std::int64_t, std::size_t> index_of;
  bool have_atoms = false;
  // Each section must list every atom once: a file cut short (a copy that
  // ended early, a full disk) must not start a run with atoms at rest.
  long long n_velocities = -1;
  std::size_t velocities_line = 0;
  std::vector<char> has_velocity;
  while (!section.empty())
    {
      std::string next;
      const std::string keyword = trim(strip_comment(section));
      if (keyword == "Atoms")
        {
          const auto hash = section.find('#');
          if (hash != std::string::npos && trim(section.substr(hash + 1)) != "sphere")
            fail(name, line_no,
                 "Atoms section is for style '" + trim(section.substr(hash + 1)) +
                   "', expected 'sphere'");
          have_atoms = true;
        }
      else if (keyword == "Velocities")
        {
          // Optional; if there, complete (as LAMMPS's read_data requires).
          if (n_velocities >= 0)
            fail(name, line_no, "second Velocities section");
          n_velocities = 0;
          velocities_line = line_no;
        }
      else
        fail(name, line_no, "unsupported section '" + keyword + "'");

      while (std::getline(in, line))
        {
          ++line_no;
          const std::string body = trim(strip_comment(line));
          if (body.empty())
            continue;
          if (std::isalpha(static_cast<unsigned char>(body[0])))
            {
              next = trim(line);
              break;
            }
          std::istringstream s(body);
          if (keyword == "Atoms")
            {
              LammpsAtom a;
              if (!(s >> a.id >> a.type >> a.diameter >> a.density >> a.position.x >>
                    a.position.y >> a.position.z))
                fail(name, line_no, "expected 'id type diameter density x y z [ix iy iz]'");
              int im[3];
              if (s >> im[0] >> im[1] >> im[2])
                a.image = {im[0], im[1], im[2]};
              if (a.type < 1 || (data.n_atom_types > 0 && a.type > data.n_atom_types))
                fail(name, line_no, "atom type " + std::to_string(a.type) + " out of range");
              if (!(a.diameter > 0.0) || !(a.density > 0.0))
                fail(name, line_no, "atom " + std::to_string(a.id) +
                                      " needs positive diameter and density");
              if (!index_of.emplace(a.id, data.atoms.size()).second)
                fail(name, line_no, "duplicate atom id " + std::to_string(a.id));
              for (int d = 0; d < 3; ++d)
                {
                  // Written positions lie in [lo, hi] (17 digits); a little
                  // slack for files other programs rounded.
                  const double slack = 1e-9 * std::max(1.0, data.hi[d] - data.lo[d]);
                  if (!(a.position[d] >= data.lo[d] - slack && a.position[d] <= data.hi[d] + slack))
                    {
                      std::ostringstream m;
                      m.precision(10);
                      m << "atom " << a.id << " lies outside the box: " << "xyz"[d] << " = "
                        << a.position[d] << " not in [" << data.lo[d] << ", " << data.hi[d]
                        << "] (" << "xyz"[d] << "lo " << "xyz"[d] << "hi of the header)";
                      fail(name, line_no, m.str());
                    }
                }
              data.atoms.push_back(a);
            }
          else
            {
              std::int64_t id;
              Vec3 vel, om;
              if (!(s >> id >> vel.x >> vel.y >> vel.z >> om.x >> om.y >> om.z))
                fail(name, line_no, "expected 'id vx vy vz wx wy wz'");
              const auto it = index_of.find(id);
              if (it == index_of.end())
                fail(name, line_no, "velocity for unknown atom id " + std::to_string(id));
              has_velocity.resize(data.atoms.size(), 0);
              if (has_velocity[it->second]++)
                fail(name, line_no, "second velocity of atom id " + std::to_string(id));
              ++n_velocities;
              data.atoms[it->second].velocity = vel;
              data.atoms[it->second].angular_velocity = om;
            }
        }
      section = next;
    }
  if (!have_atoms)
    fail(name, line_no, "no Atoms section");
  if (static_cast<long long>(data.atoms.size()) != n_atoms)
    fail(name, line_no,
         "header announces " + std::to_string(n_atoms) + " atoms, Atoms section has " +
           std::to_string(data.atoms.size()));
  if (n_velocities >= 0 && n_velocities != n_atoms)
    fail(name, line_no,
         "header announces " + std::to_string(n_atoms) + " atoms, the Velocities section (line " +
           std::to_string(velocities_line) + ") has " + std::to_string(n_velocities) +
           (n_velocities < n_atoms ? " (the file is cut short?)" : ""));
  if (data.n_atom_types == 0)
    for (const auto &a : data.atoms)
      data.n_atom_types = std::max(data.n_atom_types, a.type);
  return data;
}

ParticleState particles_from_lammps(const LammpsData &data, const std::vector<int> &fixed_types)
{
  ParticleState p;
  for (const auto &a : data.atoms)
    {
      const bool is_fixed =
        std::find(fixed_types.begin(), fixed_types.end(), a.type) != fixed_types.end();
      p.add_particle(a.id, a.position, 0.5 * a.diameter, a.mass(),
                     static_cast<unsigned int>(a.type - 1), is_fixed);
      p.velocity.back() = a.velocity;
      p.angular_velocity.back() = a.angular_velocity;
    }
  return p;
}

std::vector<double> species_masses_from_lammps(const LammpsData &data)
{
  std::vector<double> sum(data.n_atom_types, 0.0);
  std::vector<std::size_t> count(data.n_atom_types, 0);
  for (const auto &a : data.atoms)
    {
      sum[a.type - 1] += a.mass();
      ++count[a.type - 1];
    }
  for (std::size_t s = 0; s < sum.size(); ++s)
    sum[s] = count[s] ? sum[s] / count[s] : 1.0;
  return sum;
}

LammpsData lammps_data_from_particles(const ParticleState &p, std::size_t n, const Domain &domain,
                                      const std::string &title)
{
  const double pi = 3.14159265358979323846;
  if (n > p.size())
    throw std::invalid_argument("granflow::dem: lammps_data_from_particles: n > particles");
  LammpsData data;
  data.title = title;
  data.lo = domain.lo;
  data.hi = domain.hi;
  std::vector<std::size_t> order(n);
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::sort(order.begin(), order.end(),
            [&](std::size_t a, std::size_t b) { return p.id[a] < p.id[b]; });
  for (const std::size_t i : order)
    {
      LammpsAtom a;
      a.id = p.id[i];
      a.type = static_cast<int>(p.species[i]) + 1;
      a.diameter = 2.0 * p.radius[i];
      a.density = p.mass[i] / (pi / 6.0 * a.diameter * a.diameter * a.diameter);
      a.position = p.position[i];
      domain.wrap(a.position);
      for (int d = 0; d < 3; ++d)
        if (!domain.periodic[d])
          {
            // Open: the bounds are only informative (domain.h), but a data
            // file's atoms must lie inside them (read_lammps_data, LAMMPS).
            data.lo[d] = std::min(data.lo[d], a.position[d]);
            data.hi[d] = std::max(data.hi[d], a.position[d]);
          }
      a.velocity = p.velocity[i];
      a.angular_velocity = p.angular_velocity[i];
      data.n_atom_types = std::max(data.n_atom_types, a.type);
      data.atoms.push_back(a);
    }
  return data;
}

void write_lammps_data(std::ostream &out, const LammpsData &data)
{
  out << (data.title.empty() ? std::string("LAMMPS data file (granflow)") : data.title) << "\n\n"
      << data.atoms.size() << " atoms\n"
      << data.n_atom_types << " atom types\n\n"
      << std::setprecision(17);
  const char *axes[3] = {"xlo xhi", "ylo yhi", "zlo zhi"};
  for (int d = 0; d < 3; ++d)
    out << data.lo[d] << " " << data.hi[d] << " " << axes[d] << "\n";
  out << "\nAtoms # sphere\n\n";
  for (const auto &a : data.atoms)
    out << a.id << " " << a.type << " " << a.diameter << " " << a.density << " " << a.position.x
        << " " << a.position.y << " " << a.position.z << " " << a.image[0] << " " << a.image[1]
        << " " << a.image[2] << "\n";
  out << "\nVelocities\n\n";
  for (const auto &a : data.atoms)
    out << a.id << " " << a.velocity.x << " " << a.velocity.y << " " << a.velocity.z << " "
        << a.angular_velocity.x << " " << a.angular_velocity.y << " " << a.angular_velocity.z
        << "\n";
}
} // namespace granflow::dem
