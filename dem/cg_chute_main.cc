// granflow_dem_cg_chute: runs the periodic chute from a LAMMPS data file and
// coarse-grains it (coarse_graining.h): time-averaged depth profile (and
// optionally a 3D grid), flow samples, the cost per snapshot of the coarse
// graining and of the power-Voronoi tessellation. `--replicate NX NY` tiles
// the periodic box to time the step for several N (benchmarks/dpm).
#include "dem/command_line.h"
#include "dem/checkpoint.h"
#include "dem/chute.h"
#include "dem/cg_depth_profile.h"
#include "dem/coarse_graining.h"
#include "dem/lammps_data.h"
#include "dem/output_check.h"
#include "dem/power_voronoi.h"

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <string>

using namespace granflow::dem;

namespace
{
void usage()
{
  std::cerr
    << "usage: granflow_dem_cg_chute DATA_FILE N_STEPS [options]\n"
       "  --theta DEG        inclination (default 22)\n"
       "  --start N          first coarse-grained step (default 0)\n"
       "  --every N          steps between CG snapshots (default 50)\n"
       "  --kernel K         heaviside | gaussian | lucy (default heaviside)\n"
       "  --width W          CG width (default 0.5 = d_b/2)\n"
       "  --dz H             depth-profile spacing (default 0.1)\n"
       "  --box-h H          also a 3D grid of spacing H (default 0: off)\n"
       "  --voronoi-every N  time a full power-Voronoi tessellation every N steps (0 off, default 0)\n"
       "  --sample-every N   flow samples every N steps (default 1000)\n"
       "  --out PREFIX       output prefix (default cg_chute): PREFIX_profile.csv,\n"
       "                     PREFIX_box.csv, PREFIX_flow.csv, PREFIX_summary.txt\n"
       "  --replicate NX,NY  tile the periodic box NX x NY times (timing runs)\n"
       "  --save FILE        write a checkpoint (dem/checkpoint.h) at the end\n"
       "  --save-data FILE   write the end state as a LAMMPS data file (atom_style sphere;\n"
       "                     no contact history): a start for other runs at this state\n"
       "  --restart FILE     start from a checkpoint instead (DATA_FILE is then ignored;\n"
       "                     --start counts the system's own steps)\n";
}

// Tiles the particles of a periodic-x/y data set nx x ny times.
LammpsData replicate(const LammpsData &in, unsigned int nx, unsigned int ny)
{
  LammpsData out = in;
  const double lx = in.hi.x - in.lo.x, ly = in.hi.y - in.lo.y;
  out.atoms.clear();
  std::int64_t next_id = 1;
  for (unsigned int a = 0; a < nx; ++a)
    for (unsigned int b = 0; b < ny; ++b)
      for (auto atom : in.atoms)
        {
          atom.id = next_id++;
          atom.position.x += a * lx;
          atom.position.y += b * ly;
          out.atoms.push_back(atom);
        }
  out.hi.x = in.lo.x + nx * lx;
  out.hi.y = in.lo.y + ny * ly;
  return out;
}
} // namespace

int main(int argc, char **argv)
{
  std::vector<std::string> pos;
  ChuteParameters chute;
  std::uint64_t start = 0, every = 50, voronoi_every = 0, sample_every = 1000;
  std::string kernel = "heaviside", prefix = "cg_chute", save_path, save_data_path,
              restart_path;
  double width = 0.5, dz = 0.1, box_h = 0.0;
  unsigned int nx = 1, ny = 1;
  try
    {
      for (int a = 1; a < argc; ++a)
        {
          const std::string arg = argv[a];
          if (arg.rfind("--", 0) != 0)
            {
              pos.push_back(arg);
              continue;
            }
          if (a + 1 >= argc)
            throw std::invalid_argument(arg + " needs a value");
          const std::string v = argv[++a];
          if (arg == "--theta")
            chute.theta_degrees = to_double(v);
          else if (arg == "--start")
            start = to_count(v);
          else if (arg == "--every")
            every = std::max<std::uint64_t>(1, to_count(v));
          else if (arg == "--kernel")
            kernel = v;
          else if (arg == "--width")
            width = to_double(v);
          else if (arg == "--dz")
            dz = to_double(v);
          else if (arg == "--box-h")
            box_h = to_double(v);
          else if (arg == "--voronoi-every")
            voronoi_every = to_count(v);
          else if (arg == "--sample-every")
            sample_every = std::max<std::uint64_t>(1, to_count(v));
          else if (arg == "--out")
            prefix = v;
          else if (arg == "--save")
            save_path = v;
          else if (arg == "--save-data")
            save_data_path = v;
          else if (arg == "--restart")
            restart_path = v;
          else if (arg == "--replicate")
            {
              const auto comma = v.find(',');
              if (comma == std::string::npos)
                throw std::invalid_argument("--replicate needs NX,NY");
              nx = static_cast<unsigned int>(to_count(v.substr(0, comma)));
              ny = static_cast<unsigned int>(to_count(v.substr(comma + 1)));
              if (nx == 0 || ny == 0)
                throw std::invalid_argument("--replicate factors must be positive");
            }
          else
            throw std::invalid_argument("unknown option " + arg);
        }
      if (pos.size() != 2)
        throw std::invalid_argument("expected DATA_FILE and N_STEPS");
      (void)cg::parse_kernel_type(kernel);
    }
  catch (const std::exception &e)
    {
      std::cerr << "granflow_dem_cg_chute: " << e.what() << "\n";
      usage();
      return 2;
    }

  try
    {
      const std::uint64_t n_steps = to_count(pos[1]);
      DemSystem sys = [&] {
        if (!restart_path.empty())
          return read_checkpoint(restart_path);
        LammpsData data = read_lammps_data(pos[0]);
        if (nx > 1 || ny > 1)
          data = replicate(data, nx, ny);
        return make_chute(data, chute);
      }();
      if (!sys.is_set_up())
        sys.setup();
      const std::uint64_t step0 = sys.steps_done();
      const ParticleState &p = sys.particles();
      std::size_t n_flow = 0;
      double z_top = -1e300;
      for (std::size_t i = 0; i < p.size(); ++i)
        if (!p.fixed[i])
          {
            ++n_flow;
            z_top = std::max(z_top, p.position[i].z);
          }
      const double z_lo = -1.0, z_hi = std::ceil(z_top + 3.0);
      const cg::KernelType kt = cg::parse_kernel_type(kernel);
      cg::DepthProfileOptions profile_options;
      profile_options.kernel = kt;
      profile_options.width = width;
      profile_options.dz = dz;
      profile_options.z_lo = z_lo;
      profile_options.z_hi = z_hi;
      cg::DepthProfile profile(sys, profile_options);
      std::unique_ptr<cg::CoarseGrainer> box;
      std::unique_ptr<cg::TimeAveragedFields> box_avg;
      if (box_h > 0.0)
        {
          box = std::make_unique<cg::CoarseGrainer>(cg::box_grid(sys.domain(), z_lo, z_hi, box_h),
                                                    sys.domain(), kt, width);
          box_avg = std::make_unique<cg::TimeAveragedFields>(*box);
        }

      const std::string flow_path = prefix + "_flow.csv";
      std::ofstream     flow(flow_path);
      granflow::check_opened(flow, flow_path);
      write_csv_header(flow);
      write_csv_row(flow, sample_flow(sys));
      double step_seconds = 0.0, voronoi_seconds = 0.0;
      std::size_t n_voronoi = 0;
      double voronoi_phi_sum = 0.0;
      const auto t_start = std::chrono::steady_clock::now();
      std::uint64_t done = 0;
      std::cerr << "granflow_dem_cg_chute: " << n_flow << " flowing, " << p.size() - n_flow
                << " fixed, box " << sys.domain().length(0) << " x " << sys.domain().length(1)
                << ", " << n_steps << " steps, CG " << kernel << " w = " << width << " from step "
                << start << " every " << every << "\n";
      while (done < n_steps)
        {
          const std::uint64_t chunk = std::min<std::uint64_t>(every, n_steps - done);
          const auto t0 = std::chrono::steady_clock::now();
          sys.run(chunk);
          step_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
          done += chunk;
          if (sys.steps_done() >= start && chunk == every)
            {
              profile.add(sys);
              if (box_avg)
                box_avg->add(sys);
            }
          if (voronoi_every > 0 && done % voronoi_every == 0 && power_voronoi_available())
            {
              // Whole packing, every flowing particle queried; the bulk phi
              // (5 < z < 25) = sum V_p / sum V_cell cross-checks the CG phi.
              const auto t1 = std::chrono::steady_clock::now();
              std::vector<Vec3> c;
              std::vector<double> r;
              std::vector<std::size_t> q;
              for (std::size_t i = 0; i < p.size(); ++i)
                {
                  Vec3 x = p.position[i];
                  sys.domain().wrap(x);
                  if (!p.fixed[i])
                    q.push_back(c.size());
                  c.push_back(x);
                  r.push_back(p.radius[i]);
                }
              const std::vector<double> vol =
                periodic_power_cell_volumes(c, r, sys.domain(), q, 3.0);
              voronoi_seconds +=
                std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
              double vp = 0.0, vc = 0.0;
              for (std::size_t k = 0; k < q.size(); ++k)
                if (c[q[k]].z > 5.0 && c[q[k]].z < 25.0 && std::isfinite(vol[k]) && vol[k] > 0.0)
                  {
                    vp += 4.0 / 3.0 * M_PI * std::pow(r[q[k]], 3);
                    vc += vol[k];
                  }
              if (vc > 0.0)
                {
                  voronoi_phi_sum += vp / vc;
                  ++n_voronoi;
                }
            }
          if (done % sample_every == 0 || done == n_steps)
            {
              const FlowSample s = sample_flow(sys);
              write_csv_row(flow, s);
              granflow::flush_checked(flow, flow_path);
              const double el =
                std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
              std::cerr << "step " << sys.steps_done() << " t " << s.time << " <vx> " << s.mean_vx
                        << " KE/N " << s.kinetic_energy << " elapsed " << std::fixed
                        << std::setprecision(1) << el << " s ETA "
                        << el / done * (n_steps - done) << " s" << std::defaultfloat
                        << std::setprecision(6) << "\n";
            }
        }

      if (!save_path.empty())
        write_checkpoint(save_path, sys);
      if (!save_data_path.empty())
        {
          std::ostringstream o;
          write_lammps_data(o, lammps_data_from_particles(
                                 p, sys.n_owned(), sys.domain(),
                                 "granflow_dem_cg_chute end state, step " +
                                   std::to_string(sys.steps_done()) + ", theta " +
                                   std::to_string(chute.theta_degrees)));
          write_file_atomically(save_data_path, o.str());
        }
      granflow::close_checked(flow, flow_path);
      const std::string prof_path = prefix + "_profile.csv";
      std::ofstream     prof(prof_path);
      granflow::check_opened(prof, prof_path);
      profile.write_csv(prof);
      granflow::close_checked(prof, prof_path);
      if (box_avg)
        {
          const std::string box_path = prefix + "_box.csv";
          std::ofstream     bo(box_path);
          granflow::check_opened(bo, box_path);
          cg::write_csv(bo, box->grid(), box_avg->mean());
          granflow::close_checked(bo, box_path);
        }
      const std::string sum_path = prefix + "_summary.txt";
      std::ofstream     sum(sum_path);
      granflow::check_opened(sum, sum_path);
      // (0 steps: a conversion of a checkpoint to a data file, no rate)
      const double fps =
        step_seconds > 0.0 ? n_flow * static_cast<double>(n_steps) / step_seconds : 0.0;
      sum << "n_flowing " << n_flow << "\n"
          << "n_fixed " << p.size() - n_flow << "\n"
          << "box_x " << sys.domain().length(0) << "\nbox_y " << sys.domain().length(1) << "\n"
          << "theta_degrees " << chute.theta_degrees << "\n"
          << "steps " << n_steps << "\nfirst_step " << step0 << "\nfinal_time " << sys.time() << "\n"
          << "step_seconds " << step_seconds << "\n"
          << "flowing_particle_steps_per_second " << fps << "\n"
          << "seconds_per_step " << (n_steps ? step_seconds / n_steps : 0.0) << "\n"
          << "cg_kernel " << kernel << "\ncg_width " << width << "\n"
          << "cg_start_step " << start << "\ncg_every " << every << "\n"
          << "cg_snapshots " << profile.n_snapshots() << "\n"
          << "cg_profile_contacts_seconds_per_snapshot "
          << (profile.n_snapshots() ? profile.average().snapshot_seconds() / profile.n_snapshots() : 0.0) << "\n"
          << "cg_profile_grid_seconds_per_snapshot "
          << (profile.n_snapshots() ? profile.average().evaluate_seconds() / profile.n_snapshots() : 0.0) << "\n";
      if (box_avg && box_avg->n_snapshots() > 0)
        sum << "cg_box_points " << box->grid().size() << "\n"
            << "cg_box_grid_seconds_per_snapshot " << box_avg->evaluate_seconds() / box_avg->n_snapshots() << "\n";
      if (n_voronoi > 0)
        sum << "voronoi_snapshots " << n_voronoi << "\n"
            << "voronoi_seconds_per_snapshot " << voronoi_seconds / n_voronoi << "\n"
            << "voronoi_bulk_phi " << voronoi_phi_sum / n_voronoi << "\n";
      granflow::close_checked(sum, sum_path);
      std::cerr << "granflow_dem_cg_chute: " << fps << " flowing-particle-steps/s; wrote " << prefix
                << "_{profile,flow" << (box_avg ? ",box" : "") << "}.csv, " << prefix
                << "_summary.txt\n";
    }
  catch (const std::exception &e)
    {
      std::cerr << "granflow_dem_cg_chute: " << e.what() << "\n";
      return 1;
    }
  return 0;
}
