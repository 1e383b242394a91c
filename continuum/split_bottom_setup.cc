#include "split_bottom_setup.h"

#include "dem/output_check.h"

#include <deal.II/base/parameter_handler.h>
#include <deal.II/base/utilities.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>
#include <iomanip>
#include <iostream>
#include <stdexcept>

namespace granflow
{
  using namespace dealii;

  SplitBottomSetup parse_split_bottom_setup(ParameterHandler &prm)
  {
    SplitBottomSetup s;
    prm.enter_subsection("Geometry");
    s.dimension         = prm.get_integer("Dimension");
    s.inner_radius      = prm.get_double("Inner radius");
    s.outer_radius      = prm.get_double("Outer radius");
    s.split_radius      = prm.get_double("Split radius");
    s.height            = prm.get_double("Fill height");
    s.radial_cells      = prm.get_integer("Radial cells");
    s.axial_cells       = prm.get_integer("Axial cells");
    s.azimuthal_cells   = prm.get_integer("Azimuthal cells");
    s.split_refinements = prm.get_integer("Split refinements");
    prm.leave_subsection();
    prm.enter_subsection("Driving");
    s.omega = prm.get_double("Angular velocity");
    prm.leave_subsection();
    prm.enter_subsection("Output");
    s.profile_heights.clear();
    for (const auto &v : Utilities::split_string_list(prm.get("Profile heights")))
      s.profile_heights.push_back(Utilities::string_to_double(v));
    // The last height is the surface: the Surface line, the mesh
    // convergence of the band and the intruder stage's band read it.
    bool increasing = !s.profile_heights.empty() && s.profile_heights.front() > 0.;
    for (std::size_t k = 1; k < s.profile_heights.size(); ++k)
      increasing = increasing && s.profile_heights[k] > s.profile_heights[k - 1];
    if (!increasing || s.profile_heights.back() != 1.)
      throw std::invalid_argument(
        "Output/Profile heights = '" + prm.get("Profile heights") +
        "': give increasing heights z/H in (0, 1] that end with 1, the surface (for example "
        "0.25, 0.5, 0.75, 1)");
    s.profile_points = prm.get_integer("Profile points");
    prm.leave_subsection();
    prm.enter_subsection("Adaptivity");
    s.band_tolerance = prm.get_double("Band tolerance");
    prm.leave_subsection();
    if (!(s.inner_radius > 0.) || !(s.split_radius > s.inner_radius) ||
        !(s.outer_radius > s.split_radius))
      throw std::invalid_argument("Geometry: need 0 < Inner radius < Split radius < Outer radius");
    if (!(s.height > 0.))
      throw std::invalid_argument("Geometry: Fill height must be positive");
    prm.enter_subsection("Material");
    const double d = prm.get_double("Particle diameter");
    prm.leave_subsection();
    if (d > 0. && s.height < 2. * d)
      throw std::invalid_argument(
        "Geometry: Fill height = " + std::to_string(s.height) + " m is less than two grain "
        "diameters (Material/Particle diameter = " + std::to_string(d) +
        " m): a continuum needs a layer many grains deep; raise the Fill height");
    // The cell is studied up to H/R_s ~ 1 (Table 6.1's deepest fill is
    // 0.94 R_s; above ~0.7 the band closes below the surface, the dome
    // regime). Far beyond, the coarse mesh's cells turn into needles and
    // the linear solver fails with a message that does not say why.
    if (s.height > 2. * s.split_radius)
      throw std::invalid_argument(
        "Geometry: Fill height = " + std::to_string(s.height) + " m is " +
        std::to_string(s.height / s.split_radius) +
        " Split radius; the split-bottom cell is solved for H/R_s up to 2 (experiments and "
        "the dissertation: up to ~1, the dome regime from ~0.7): lower the Fill height or "
        "raise the radii");
    if (!std::isfinite(s.omega))
      throw std::invalid_argument("Driving: Angular velocity must be finite");
    return s;
  }

  std::vector<double> radial_steps(const SplitBottomSetup &s)
  {
    const double       h     = (s.outer_radius - s.inner_radius) / s.radial_cells;
    const unsigned int n_in  = std::max(1u, unsigned(std::round((s.split_radius - s.inner_radius) / h)));
    const unsigned int n_out = std::max(1u, unsigned(std::round((s.outer_radius - s.split_radius) / h)));
    std::vector<double> steps(n_in, (s.split_radius - s.inner_radius) / n_in);
    steps.insert(steps.end(), n_out, (s.outer_radius - s.split_radius) / n_out);
    return steps;
  }

  std::vector<double> profile_radii(const SplitBottomSetup &s)
  {
    std::vector<double> r;
    const unsigned int  n = s.profile_points;
    for (unsigned int k = 0; k < n; ++k)
      r.push_back(s.inner_radius +
                  (s.outer_radius - s.inner_radius) * (1e-9 + (1. - 2e-9) * k / (n - 1.)));
    return r;
  }

  BandProfiles fit_band_profiles(const SplitBottomSetup &, std::vector<double> r,
                                 std::vector<std::vector<double>> omega)
  {
    BandProfiles b;
    for (const auto &w : omega)
      b.fits.push_back(fit_shear_band(r, w));
    b.r     = std::move(r);
    b.omega = std::move(omega);
    return b;
  }

  double band_change(const BandProfiles &previous, const BandProfiles &current,
                     const SplitBottomSetup &setup, unsigned int cycle, std::size_t n_cells,
                     std::size_t n_dofs, std::ostream *log)
  {
    double change = previous.fits.empty() ? INFINITY : 0.;
    for (std::size_t h = 0; h < current.fits.size(); ++h)
      {
        const auto &f  = current.fits[h];
        double      dc = NAN, dw = NAN;
        if (!previous.fits.empty() && f.valid && previous.fits[h].valid)
          {
            dc     = std::abs(f.centre - previous.fits[h].centre) / f.width;
            dw     = std::abs(f.width - previous.fits[h].width) / f.width;
            change = std::max({change, dc, dw});
          }
        if (log)
          *log << cycle << ',' << n_cells << ',' << n_dofs << ',' << setup.profile_heights[h]
               << ',' << f.centre << ',' << f.width << ',' << dc << ',' << dw << '\n'
               << std::flush;
      }
    return change;
  }

  void write_band_results(const std::string &dir, const SplitBottomSetup &setup,
                          const BandProfiles &b, const std::string &description)
  {
    std::ofstream csv(dir + "/omega_profiles.csv");
    csv << "r";
    for (const double zh : setup.profile_heights)
      csv << ",omega_z" << zh;
    csv << '\n' << std::setprecision(10);
    for (std::size_t k = 0; k < b.r.size(); ++k)
      {
        csv << b.r[k];
        for (const auto &w : b.omega)
          csv << ',' << w[k];
        csv << '\n';
      }
    std::ofstream fit_csv(dir + "/band_fits.csv");
    fit_csv << "z_over_H,z,R_c,W,residual_symmetric,a0,a1,a2,residual_asymmetric,n_points,"
               "status,omega_min,omega_max\n"
            << std::setprecision(10);
    for (std::size_t h = 0; h < b.fits.size(); ++h)
      {
        const auto &f = b.fits[h];
        // R_c and W only where they describe a band inside the cell.
        fit_csv << setup.profile_heights[h] << ',' << setup.profile_heights[h] * setup.height
                << ',' << (f.valid ? f.centre : NAN) << ',' << (f.valid ? f.width : NAN) << ','
                << f.residual_symmetric << ',' << f.a0 << ',' << f.a1 << ',' << f.a2 << ','
                << f.residual_asymmetric << ',' << f.n_points << ',' << to_string(f.status)
                << ',' << f.omega_min << ',' << f.omega_max << '\n';
      }
    close_checked(csv, dir + "/omega_profiles.csv"); // a full disk names the file
    close_checked(fit_csv, dir + "/band_fits.csv");

    const auto why = [](const ShearBandFit &f) {
      std::ostringstream o;
      o << "no shear band inside the cell (" << to_string(f.status) << "): ";
      if (f.status == BandStatus::no_crossing)
        o << "omega stays " << (f.omega_min > 0.5 ? "above" : "below") << " 1/2 (" << f.omega_min
          << " .. " << f.omega_max << ")";
      else if (f.status == BandStatus::centre_outside)
        o << "the erf fit's centre or width falls outside the cell, so omega(r) is no band";
      else
        o << "only " << f.n_points << " points have omega in (0.02, 0.98)";
      return o.str();
    };
    std::cout << "Split-bottom cell, H/R_s = " << setup.height / setup.split_radius << ", "
              << description << '\n';
    for (std::size_t h = 0; h < b.fits.size(); ++h)
      if (b.fits[h].valid)
        std::cout << "  z/H = " << setup.profile_heights[h] << ": R_c = " << b.fits[h].centre
                  << " m, W = " << b.fits[h].width << " m (erf fit rms "
                  << b.fits[h].residual_symmetric << ", asymmetric "
                  << b.fits[h].residual_asymmetric << ")\n";
      else
        std::cout << "  z/H = " << setup.profile_heights[h] << ": " << why(b.fits[h]) << '\n';
    if (setup.dimension == 3)
      std::cout << "  azimuthal symmetry: largest |omega - mean over theta| = "
                << b.azimuthal_deviation << '\n';
    const auto &top = b.fits.back();
    if (top.valid)
      std::cout << "Surface: (R_s - R_c)/R_s = "
                << (setup.split_radius - top.centre) / setup.split_radius
                << " (experiments, Eq. 6.3: (H/R_s)^(5/2) = "
                << std::pow(setup.height / setup.split_radius, 2.5) << ")" << std::endl;
    else
      std::cout << "Surface: " << why(top)
                << " (in deep cells the band closes below the surface: the dome regime; "
                   "Eq. 6.3 does not apply)"
                << std::endl;
  }
} // namespace granflow
