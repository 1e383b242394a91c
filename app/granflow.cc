// granflow SCENE.prm [--set "Section/Entry=value"]...
// One executable for every scene: it reads the scene's name, declares only
// that scene's sections, and builds only the stages the scene needs.
#include "continuum/couette_scene.h"
#include "continuum/chute_scene.h"
#include "continuum/split_bottom_scene.h"
#include "dem/memory_guard.h"
#include "dpm_chute_scene.h"
#include "intruder_scene.h"
#include "dpm_plate_shear_scene.h"
#include "dpm_split_bottom_scene.h"
#include "output_folder.h"
#include "parameter_record.h"
#include "scene_input.h"
#include "version.h"

#include "dem/checkpoint.h"

#include <deal.II/base/exceptions.h>
#include <deal.II/base/mpi.h>
#include <deal.II/base/parameter_handler.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>

#include <unistd.h>

namespace
{
  void print_usage()
  {
    std::cout
      << "usage: granflow SCENE.prm|SCENE.json [--set \"Section/Entry=value\"]... [--overwrite]\n"
         "       granflow --print-parameters SCENE_NAME [--format prm|json]\n"
         "                (all entries with their defaults and documentation; prm, the\n"
         "                default: a parameter file to start a scene from; json: each\n"
         "                entry's value, default, documentation and pattern, for tools)\n"
         "       granflow SCENE.prm [--set ...]... --print-resolved\n"
         "                (the resolved parameters a run would write to OUTPUT/parameters.prm,\n"
         "                to stdout; nothing runs and nothing is written)\n"
         "       granflow --version   (version, git commit and deal.II version)\n"
         "scenes: couette, split_bottom, chute, dpm_chute, dpm_plate_shear, dpm_split_bottom,\n"
         "        chute_intruders, plane_shear_intruders\n"
         "A run writes OUTPUT/parameters.prm (Output/Directory): every entry, paths made\n"
         "absolute, so `granflow OUTPUT/parameters.prm` repeats it from any folder. It is\n"
         "written once the scene has checked its inputs: a rejected input leaves it as it was.\n"
         "A run that ends well writes OUTPUT/run_complete; a folder holding one is refused\n"
         "(its results would be lost) unless\n"
         "  --overwrite   replace the finished run's results, which are moved to\n"
         "                OUTPUT/previous_run/ first (or GRANFLOW_OVERWRITE=1 in the\n"
         "                environment, for scripts that regenerate results on purpose)\n"
         "or the run continues a checkpoint of that folder (DPM: Particles/Restart from).\n"
         "A run locks its folder (OUTPUT/.granflow.lock): a second run into it is refused.\n";
  }

  /// The entry `name` of subsection path `sections` (empty if undeclared).
  std::string entry_or_empty(dealii::ParameterHandler &prm, const std::vector<std::string> &sections,
                             const std::string &name)
  {
    std::string value;
    for (const auto &s : sections)
      prm.enter_subsection(s);
    try
      {
        value = prm.get(name);
      }
    catch (const dealii::ExceptionBase &)
      {}
    for (std::size_t k = 0; k < sections.size(); ++k)
      prm.leave_subsection();
    return value;
  }

  /// A continuum mesh whose uniform refinement alone cannot fit in memory is
  /// refused before the run spends hours getting there: the coarse mesh's
  /// cells times 2^(dim Global refinements), about 13 (2D) or 25 (3D)
  /// Taylor-Hood DoFs per cell, at least 1 kB (2D) or 2 kB (3D) of matrix
  /// and solver per DoF (measured: 5.5 GB per rank for 0.97M DoFs of the 3D
  /// ring on 2 ranks, 11 kB per DoF), against the physical memory of the
  /// nodes the run has. A lower bound: adaptive cycles add to it.
  void check_mesh_fits_memory(dealii::ParameterHandler &prm, const std::string &scene,
                              MPI_Comm comm)
  {
    const std::string r = entry_or_empty(prm, {"Solver"}, "Global refinements");
    if (r.empty())
      return;
    const auto number = [&](const std::string &name) {
      const std::string v = entry_or_empty(prm, {"Geometry"}, name);
      return v.empty() ? 1. : std::stod(v);
    };
    unsigned int dim = 2;
    double       coarse = 1.;
    if (scene == "couette")
      {
        const bool planar = entry_or_empty(prm, {"Geometry"}, "Formulation") == "planar";
        const double radial = number("Radial cells");
        coarse = (radial > 0 ? radial : planar ? 8 : 64) *
                 (planar ? number("Azimuthal cells") : number("Axial cells"));
      }
    else if (scene == "split_bottom")
      {
        dim = static_cast<unsigned int>(number("Dimension"));
        coarse = number("Radial cells") * number("Axial cells") *
                 (dim == 3 ? number("Azimuthal cells") : 1.);
      }
    else if (scene == "chute")
      coarse = number("Cells along the slope") * number("Cells over the depth");
    const int    refinements = std::stoi(r);
    const double cells = coarse * std::pow(2., dim * refinements);
    const double dofs  = cells * (dim == 3 ? 25. : 13.);
    const double bytes = dofs * (dim == 3 ? 2048. : 1024.);
    // The memory of the nodes: this node's times the nodes (ranks / ranks
    // per node).
    MPI_Comm node;
    MPI_Comm_split_type(comm, MPI_COMM_TYPE_SHARED, 0, MPI_INFO_NULL, &node);
    int on_node = 1, n_ranks = 1;
    MPI_Comm_size(node, &on_node);
    MPI_Comm_size(comm, &n_ranks);
    MPI_Comm_free(&node);
    const double node_bytes = granflow::dem::available_memory_bytes();
    const double available = node_bytes * std::max(1, n_ranks / std::max(1, on_node));
    std::ostringstream m; // rank 0 decides: the nodes' memories may differ
    if (node_bytes > 0 && bytes > available)
      {
        m.precision(3);
        // Name what makes the mesh too large: the refinements, or (with few
        // of them) the coarse mesh's cell counts in Geometry.
        const bool coarse_too_large = bytes / std::pow(2., dim * refinements) > available;
        if (coarse_too_large)
          m << "the coarse mesh does not fit in memory: the Geometry cell counts give " << coarse
            << " coarse cells (" << cells << " after " << refinements
            << " global refinements)";
        else
          m << "Solver/Global refinements = " << refinements << " does not fit in memory: "
            << coarse << " coarse cells refined " << refinements << " times are " << cells
            << " cells";
        m << ", about " << dofs << " DoFs, which need at least "
          << bytes / 1e9 << " GB, and the run has " << available / 1e9 << " GB; "
          << (coarse_too_large ? "lower the Geometry cell counts (Radial, Axial, Azimuthal "
                                 "cells, or the chute's cells)" :
                                 "lower Global refinements (each step multiplies the mesh by " +
                                   std::to_string(1u << dim) + ") or the coarse cells")
          << ", or run on more nodes";
      }
    granflow::throw_on_all_ranks(m.str(), comm);
  }
} // namespace

int main(int argc, char **argv)
{
  using namespace granflow;
  dealii::Utilities::MPI::MPI_InitFinalize mpi(argc, argv, 1);
  const MPI_Comm comm = MPI_COMM_WORLD;
  const bool     root = dealii::Utilities::MPI::this_mpi_process(comm) == 0;
  std::string    output_dir; // named in the messages of I/O errors without a path
  try
    {
      std::string              file, print_scene, format;
      std::vector<std::string> overrides;
      const char *overwrite_env = std::getenv("GRANFLOW_OVERWRITE");
      bool overwrite = overwrite_env && std::string(overwrite_env) == "1";
      bool print_resolved = false;
      for (int i = 1; i < argc; ++i)
        {
          const std::string a = argv[i];
          if (a == "--help" || a == "-h")
            {
              if (root)
                print_usage();
              return 0;
            }
          if (a == "--version")
            {
              if (root)
                std::cout << version_line() << "\n"
                          << "deal.II " << dealii_version() << std::endl;
              return 0;
            }
          if (a == "--overwrite")
            overwrite = true;
          else if (a == "--print-resolved")
            print_resolved = true;
          else if (a == "--set" && i + 1 >= argc)
            throw InputError("--set needs an argument: --set \"Section/Entry=value\"");
          else if (a == "--set")
            overrides.push_back(argv[++i]);
          else if (a.rfind("--set=", 0) == 0)
            overrides.push_back(a.substr(6));
          else if (a == "--print-parameters" && i + 1 < argc)
            print_scene = argv[++i];
          else if (a == "--format" && i + 1 < argc)
            format = argv[++i];
          else if (a.rfind("--format=", 0) == 0)
            format = a.substr(9);
          else if (!a.empty() && a[0] == '-')
            throw InputError("unknown option '" + a + "' (see --help)");
          else if (file.empty())
            file = a;
          else
            throw InputError("more than one scene file given");
        }
      if (!format.empty() && format != "prm" && format != "json")
        throw InputError("--format '" + format + "': expected prm or json");
      if (!format.empty() && print_scene.empty())
        throw InputError("--format goes with --print-parameters SCENE_NAME");
      if (!print_scene.empty())
        {
          dealii::ParameterHandler prm;
          declare_scene(prm, print_scene);
          if (root)
            {
              prm.print_parameters(std::cout, format == "json" ? dealii::ParameterHandler::JSON :
                                                                 dealii::ParameterHandler::PRM);
              std::cout << std::flush;
            }
          return 0;
        }
      if (file.empty())
        {
          if (root)
            print_usage();
          return 2;
        }

      const std::string        scene = detect_scene(file, overrides);
      dealii::ParameterHandler prm;
      declare_scene(prm, scene);
      read_scene(prm, file, overrides);

      if (print_resolved)
        {
          // What OUTPUT/parameters.prm would hold; nothing runs or is written.
          if (root)
            write_parameter_record(prm, file, std::cout);
          return 0;
        }
      prm.enter_subsection("Output");
      const std::string dir = prm.get("Directory");
      prm.leave_subsection();
      output_dir = dir;
      // The record as read, before a scene's own reading touches anything.
      std::ostringstream record;
      write_parameter_record(prm, file, record);
      // A restart from a checkpoint of its own folder continues that run:
      // its folder is not refused as finished.
      bool continues = false;
      try
        {
          prm.enter_subsection("Particles");
          const std::string restart = prm.get("Restart from");
          prm.leave_subsection();
          const auto base = std::filesystem::path(file).parent_path();
          continues = !restart.empty() &&
                      file_is_in_folder(std::filesystem::path(restart).is_absolute() ?
                                          restart :
                                          (base / restart).lexically_normal().string(),
                                        dir);
        }
      catch (const dealii::ExceptionBase &)
        {
          prm.leave_subsection(); // the scene has no restarts
        }
      OutputFolder folder(dir, comm, overwrite, continues, record.str());
      // Replacing a folder's results on purpose: its later checkpoint, if
      // any, goes aside rather than staying as the folder's checkpoint.
      if (overwrite)
        dem::set_later_checkpoint_policy(dem::LaterCheckpoint::moved_aside);
      if (root)
        std::cout << "granflow: scene " << scene << " from " << file << ", output in " << dir
                  << "/ (resolved parameters go to " << dir
                  << "/parameters.prm once the inputs are checked)" << std::endl;
      // The DPM scenes call inputs_checked() once their inputs passed their
      // checks; the others have checked what granflow can check here.
      const bool scene_checks = scene == "dpm_chute" || scene == "dpm_plate_shear" ||
                                scene == "dpm_split_bottom";
      check_mesh_fits_memory(prm, scene, comm);
      if (!scene_checks)
        inputs_checked();
      try
        {
          if (scene == "couette")
            run_couette(prm, comm);
          else if (scene == "split_bottom")
            run_split_bottom(prm, comm);
          else if (scene == "chute")
            run_chute(prm, comm);
          else if (scene == "dpm_chute")
            run_dpm_chute(prm, file, comm);
          else if (scene == "chute_intruders" || scene == "plane_shear_intruders")
            {
              // Closed-form base flows, serial; on several ranks only rank 0 runs.
              if (root)
                (scene == "chute_intruders" ? run_chute_intruders : run_plane_shear_intruders)(prm);
            }
          else if (scene == "dpm_plate_shear")
            run_dpm_plate_shear(prm, file, comm);
          else if (scene == "dpm_split_bottom")
            {
              if (dealii::Utilities::MPI::n_mpi_processes(comm) > 1)
                throw InputError("the dpm_split_bottom scene (a rotationally periodic wedge) runs on "
                                 "one rank");
              run_dpm_split_bottom(prm, file);
            }
        }
      catch (const std::invalid_argument &)
        {
          // A scene that checks its inputs as it runs refused them: the
          // record of the folder's results is put back.
          if (!scene_checks)
            folder.restore_previous_record();
          throw;
        }
      folder.mark_complete();
      return 0;
    }
  catch (const dealii::ExceptionBase &e)
    {
      // deal.II's own message without its source-location preamble.
      if (root)
        {
          std::cerr << "granflow: error: ";
          // deal.II's ExcIO (a failed VTU write) names no file and explains
          // at length what it might be: say where instead.
          const std::string name = e.get_exc_name();
          if (!output_dir.empty() && name.find("ExcIO") != std::string::npos)
            std::cerr << "an input/output error (deal.II " << name
                      << ") while writing into Output/Directory " << output_dir
                      << ": is the disk full, or the folder not writable?";
          else
            e.print_info(std::cerr);
          std::cerr << std::endl;
        }
      return 1;
    }
  catch (const std::bad_alloc &)
    {
      std::cerr << "granflow: error: out of memory (on rank "
                << dealii::Utilities::MPI::this_mpi_process(comm)
                << "): lower Solver/Global refinements or the coarse cells (continuum), "
                   "Particles/Number (DPM), or run on more nodes"
                << std::endl;
      return 1;
    }
  catch (const std::filesystem::filesystem_error &e)
    {
      // Its what() names the operation; the paths said plainly.
      if (root)
        std::cerr << "granflow: error: " << e.code().message() << ": " << e.path1().string()
                  << (e.path2().empty() ? std::string() : " -> " + e.path2().string()) << " ("
                  << e.what() << ")" << std::endl;
      return 1;
    }
  catch (const std::exception &e)
    {
      if (root)
        std::cerr << "granflow: error: " << e.what() << std::endl;
      return 1;
    }
}
