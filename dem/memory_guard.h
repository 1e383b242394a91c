// A particle count that cannot fit in this machine's memory is refused
// before anything is allocated (a fill height of 1e6 d_b would otherwise
// run until the machine swaps or the kernel kills it).
#pragma once

#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>

#include <cstddef>
#include <sstream>
#include <stdexcept>
#include <string>

namespace granflow::dem
{
  /// A lower bound of the memory per particle: state (position, velocity,
  /// angular velocity, force, torque, radius, mass, ids: ~160 B), the
  /// neighbour list and the contact history (~10 neighbours: ~600 B). Only a
  /// count that is impossible by this bound is refused.
  constexpr double bytes_per_particle_at_least = 700.;

  /// Throws std::invalid_argument naming `what_sets_it` (the entries that
  /// give the count) when `n` particles need more than the physical memory
  /// of this node times `n_nodes`.
  /// The memory this process may use: the node's physical memory, or the
  /// address-space limit (ulimit -v) where that is lower.
  inline double available_memory_bytes()
  {
    double bytes = static_cast<double>(::sysconf(_SC_PHYS_PAGES)) *
                   static_cast<double>(::sysconf(_SC_PAGESIZE));
    struct rlimit limit;
    if (::getrlimit(RLIMIT_AS, &limit) == 0 && limit.rlim_cur != RLIM_INFINITY)
      bytes = std::min(bytes, static_cast<double>(limit.rlim_cur));
    return bytes;
  }

  inline void check_particles_fit_in_memory(double n, const std::string &what_sets_it,
                                            int n_nodes = 1)
  {
    const double node_bytes = available_memory_bytes();
    const double need = n * bytes_per_particle_at_least;
    if (node_bytes > 0. && need > node_bytes * n_nodes)
      {
        std::ostringstream m;
        m.precision(3);
        m << what_sets_it << " gives " << n << " particles, which need at least " << need / 1e9
          << " GB (" << bytes_per_particle_at_least << " B per particle), and the run has "
          << node_bytes * n_nodes / 1e9 << " GB: lower it";
        throw std::invalid_argument(m.str());
      }
  }
} // namespace granflow::dem
