#include "coupling/cg_projection.h"

#include "dem/coarse_graining.h"
#include "dem/output_check.h"

#include <deal.II/base/quadrature_lib.h>
#include <deal.II/dofs/dof_handler.h>
#include <deal.II/dofs/dof_tools.h>
#include <deal.II/fe/fe_q.h>
#include <deal.II/fe/fe_values.h>
#include <deal.II/fe/mapping_q1.h>
#include <deal.II/grid/tria.h>
#include <deal.II/lac/affine_constraints.h>
#include <deal.II/lac/dynamic_sparsity_pattern.h>
#include <deal.II/lac/precondition.h>
#include <deal.II/lac/solver_cg.h>
#include <deal.II/lac/solver_control.h>
#include <deal.II/lac/sparse_matrix.h>
#include <deal.II/lac/sparsity_pattern.h>
#include <deal.II/lac/vector.h>
#include <deal.II/numerics/data_out.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <map>
#include <sstream>
#include <stdexcept>

namespace granflow::coupling
{
  using namespace dealii;

  std::size_t GridData::n_points() const
  {
    std::size_t n = 1;
    for (int a = 0; a < 3; ++a)
      if (resolved[a])
        n *= coordinates[a].size();
    return n;
  }

  std::size_t GridData::column(const std::string &name) const
  {
    const auto it = std::find(names.begin(), names.end(), name);
    if (it == names.end())
      throw std::invalid_argument("CG grid data has no column '" + name + "'");
    return static_cast<std::size_t>(it - names.begin());
  }

  double GridData::interpolate(std::size_t col, const std::array<double, 3> &x) const
  {
    // Per axis: the two bracketing indices and the weight of the upper one.
    std::array<std::array<std::size_t, 2>, 3> idx{};
    std::array<double, 3> t{{0., 0., 0.}};
    std::array<std::size_t, 3> stride{{1, 1, 1}};
    std::size_t s = 1;
    for (int a = 0; a < 3; ++a)
      {
        stride[a] = s;
        if (!resolved[a])
          continue;
        const std::vector<double> &c = coordinates[a];
        const std::size_t n = c.size();
        s *= n;
        if (n == 1)
          continue;
        if (periodic[a])
          {
            const double h = period[a] / n;
            double u = (x[a] - c[0]) / h;
            u -= n * std::floor(u / n);
            const std::size_t k = std::min(static_cast<std::size_t>(u), n - 1);
            idx[a] = {{k, (k + 1) % n}};
            t[a] = std::clamp(u - k, 0., 1.);
          }
        else
          {
            const double xa = std::clamp(x[a], c.front(), c.back());
            std::size_t k =
              static_cast<std::size_t>(std::upper_bound(c.begin(), c.end(), xa) - c.begin());
            k = std::clamp<std::size_t>(k, 1, n - 1) - 1;
            idx[a] = {{k, k + 1}};
            t[a] = (xa - c[k]) / (c[k + 1] - c[k]);
          }
      }
    const std::vector<double> &v = values[col];
    double sum = 0.;
    for (unsigned int corner = 0; corner < 8; ++corner)
      {
        double w = 1.;
        std::size_t p = 0;
        for (int a = 0; a < 3; ++a)
          {
            const unsigned int hi = (corner >> a) & 1u;
            if (!resolved[a] || coordinates[a].size() == 1)
              {
                if (hi)
                  w = 0.;
                continue;
              }
            w *= hi ? t[a] : 1. - t[a];
            p += idx[a][hi] * stride[a];
          }
        if (w != 0.)
          sum += w * v[p];
      }
    return sum;
  }

  GridData grid_data(const dem::cg::Grid &grid, const dem::cg::Fields &fields)
  {
    // Same columns as dem::cg::write_csv (one writer of the layout: parse it).
    std::ostringstream csv;
    dem::cg::write_csv(csv, grid, fields);
    std::istringstream in(csv.str());
    std::string header;
    std::getline(in, header);
    GridData d;
    d.resolved = grid.resolved;
    std::vector<std::string> all;
    {
      std::istringstream h(header);
      std::string name;
      while (std::getline(h, name, ','))
        all.push_back(name);
    }
    const unsigned int n_coord = grid.dim();
    d.names.assign(all.begin() + n_coord, all.end());
    d.values.assign(d.names.size(), std::vector<double>(grid.size()));
    for (int a = 0; a < 3; ++a)
      if (grid.resolved[a])
        {
          d.periodic[a] = grid.periodic[a];
          d.period[a] = grid.hi[a] - grid.lo[a];
          const std::size_t stride = a == 0 ? 1 : a == 1 ? grid.n[0] : std::size_t(grid.n[0]) * grid.n[1];
          for (unsigned int k = 0; k < grid.n[a]; ++k)
            d.coordinates[a].push_back(grid.point(k * stride)[a]);
        }
    std::string line;
    for (std::size_t p = 0; p < grid.size() && std::getline(in, line); ++p)
      {
        std::istringstream l(line);
        std::string cell;
        for (unsigned int c = 0; std::getline(l, cell, ','); ++c)
          if (c >= n_coord)
            d.values[c - n_coord][p] = std::stod(cell);
      }
    return d;
  }

  GridData read_grid_data_csv(const std::string &path)
  {
    std::ifstream in(path);
    if (!in)
      throw std::runtime_error("cannot open CG file " + path);
    std::string line;
    if (!std::getline(in, line))
      throw std::runtime_error(path + ": empty file");
    std::vector<std::string> names;
    {
      std::istringstream h(line);
      std::string name;
      while (std::getline(h, name, ','))
        names.push_back(name);
    }
    GridData d;
    std::vector<int> coord_axis;
    for (const std::string &n : names)
      {
        if (n == "x" || n == "y" || n == "z")
          coord_axis.push_back(n[0] - 'x');
        else
          break;
      }
    if (coord_axis.empty())
      throw std::runtime_error(path + ": no coordinate columns (x, y, z) at the start");
    for (const int a : coord_axis)
      d.resolved[a] = true;
    d.names.assign(names.begin() + coord_axis.size(), names.end());
    d.values.assign(d.names.size(), {});
    std::array<std::vector<double>, 3> raw;
    for (std::size_t lineno = 2; std::getline(in, line); ++lineno)
      {
        if (line.empty())
          continue;
        std::istringstream l(line);
        std::string cell;
        std::size_t c = 0;
        for (; std::getline(l, cell, ','); ++c)
          {
            char *end = nullptr;
            const double v = std::strtod(cell.c_str(), &end);
            if (end == cell.c_str() || c >= names.size())
              throw std::runtime_error(path + ":" + std::to_string(lineno) + ": bad value '" + cell + "'");
            if (c < coord_axis.size())
              raw[coord_axis[c]].push_back(v);
            else
              d.values[c - coord_axis.size()].push_back(v);
          }
        if (c != names.size())
          throw std::runtime_error(path + ":" + std::to_string(lineno) + ": expected " +
                                   std::to_string(names.size()) + " columns");
      }
    for (const int a : coord_axis)
      {
        std::vector<double> u = raw[a];
        std::sort(u.begin(), u.end());
        u.erase(std::unique(u.begin(), u.end()), u.end());
        d.coordinates[a] = u;
      }
    if (d.n_points() != d.values[0].size())
      throw std::runtime_error(path + ": the points do not form a regular grid");
    return d;
  }

  namespace
  {
    template <int dim>
    std::array<double, 3> particle_point(const Point<dim> &q, const std::array<int, dim> &axes)
    {
      std::array<double, 3> x{{0., 0., 0.}};
      for (int d = 0; d < dim; ++d)
        x[axes[d]] = q[d];
      return x;
    }

    template <int dim>
    void check_axes(const GridData &data, const std::array<int, dim> &axes)
    {
      for (int d = 0; d < dim; ++d)
        if (axes[d] < 0 || axes[d] > 2 || !data.resolved[axes[d]])
          throw std::invalid_argument("mesh axis " + std::to_string(d) +
                                      " is not a resolved axis of the CG grid");
    }
  } // namespace

  template <int dim>
  void project(const DoFHandler<dim, dim> &dof, const GridData &data, std::size_t column,
               const std::array<int, dim> &axes, Vector<double> &result)
  {
    check_axes<dim>(data, axes);
    const FiniteElement<dim> &fe = dof.get_fe();
    AffineConstraints<double> constraints;
    DoFTools::make_hanging_node_constraints(dof, constraints);
    constraints.close();
    DynamicSparsityPattern dsp(dof.n_dofs());
    DoFTools::make_sparsity_pattern(dof, dsp, constraints, false);
    SparsityPattern sp;
    sp.copy_from(dsp);
    SparseMatrix<double> mass(sp);
    Vector<double> rhs(dof.n_dofs());
    // The grid interpolant has kinks on every grid line: iterated Gauss with
    // sub-intervals no longer than the grid spacing (exact for the
    // interpolant when mesh lines fall on grid lines).
    unsigned int m = 1;
    for (const auto &cell : dof.get_triangulation().active_cell_iterators())
      for (int d = 0; d < dim; ++d)
        {
          const std::vector<double> &c = data.coordinates[axes[d]];
          if (c.size() < 2)
            continue;
          const double h = data.periodic[axes[d]] ? data.period[axes[d]] / c.size()
                                                  : (c.back() - c.front()) / (c.size() - 1);
          m = std::max(m, static_cast<unsigned int>(std::ceil(cell->extent_in_direction(d) / h - 1e-9)));
        }
    const QIterated<dim> quad(QGauss<1>(fe.degree + 1), m);
    FEValues<dim> fv(fe, quad, update_values | update_quadrature_points | update_JxW_values);
    const unsigned int n = fe.n_dofs_per_cell();
    FullMatrix<double> cm(n, n);
    Vector<double> cr(n);
    std::vector<types::global_dof_index> ids(n);
    for (const auto &cell : dof.active_cell_iterators())
      {
        fv.reinit(cell);
        cm = 0.;
        cr = 0.;
        for (unsigned int q = 0; q < quad.size(); ++q)
          {
            const double f = data.interpolate(column, particle_point<dim>(fv.quadrature_point(q), axes));
            for (unsigned int i = 0; i < n; ++i)
              {
                const double phi_i = fv.shape_value(i, q) * fv.JxW(q);
                cr(i) += f * phi_i;
                for (unsigned int j = 0; j < n; ++j)
                  cm(i, j) += phi_i * fv.shape_value(j, q);
              }
          }
        cell->get_dof_indices(ids);
        constraints.distribute_local_to_global(cm, cr, ids, mass, rhs);
      }
    result.reinit(dof.n_dofs());
    SolverControl control(10 * dof.n_dofs() + 100, 1e-13 * rhs.l2_norm() + 1e-300);
    SolverCG<Vector<double>> cg(control);
    PreconditionSSOR<SparseMatrix<double>> pre;
    pre.initialize(mass, 1.2);
    cg.solve(mass, result, rhs, pre);
    constraints.distribute(result);
  }

  template <int dim>
  void write_projection(const Triangulation<dim, dim> &mesh, unsigned int degree,
                        const GridData &data, const std::array<int, dim> &axes,
                        const std::string &vtu_path, const std::string &csv_path)
  {
    check_axes<dim>(data, axes);
    const FE_Q<dim> fe(degree);
    DoFHandler<dim> dof(mesh);
    dof.distribute_dofs(fe);
    std::vector<Vector<double>> fields(data.names.size());
    for (std::size_t c = 0; c < data.names.size(); ++c)
      project<dim>(dof, data, c, axes, fields[c]);

    if (!vtu_path.empty())
      {
        DataOut<dim> out;
        out.attach_dof_handler(dof);
        for (std::size_t c = 0; c < data.names.size(); ++c)
          out.add_data_vector(fields[c], data.names[c]);
        out.build_patches(degree);
        std::ofstream f(vtu_path);
        check_opened(f, vtu_path);
        out.write_vtu(f);
        close_checked(f, vtu_path);
      }
    if (!csv_path.empty())
      {
        std::ofstream f(csv_path);
        check_opened(f, csv_path);
        std::map<types::global_dof_index, Point<dim>> support;
        DoFTools::map_dofs_to_support_points(MappingQ1<dim>(), dof, support);
        static const char *axis_name[3] = {"x", "y", "z"};
        for (int d = 0; d < dim; ++d)
          f << (d ? "," : "") << axis_name[axes[d]];
        for (const std::string &n : data.names)
          f << ',' << n;
        f << '\n' << std::setprecision(10);
        // Rows sorted by coordinate (last mesh axis slowest) for plotting.
        std::vector<std::pair<Point<dim>, types::global_dof_index>> rows;
        for (const auto &s : support)
          rows.emplace_back(s.second, s.first);
        std::sort(rows.begin(), rows.end(), [](const auto &a, const auto &b) {
          for (int d = dim - 1; d >= 0; --d)
            if (a.first[d] != b.first[d])
              return a.first[d] < b.first[d];
          return false;
        });
        for (const auto &r : rows)
          {
            for (int d = 0; d < dim; ++d)
              f << (d ? "," : "") << r.first[d];
            for (const auto &v : fields)
              f << ',' << v(r.second);
            f << '\n';
          }
        close_checked(f, csv_path);
      }
  }

  template void project<1>(const DoFHandler<1, 1> &, const GridData &, std::size_t,
                           const std::array<int, 1> &, Vector<double> &);
  template void project<2>(const DoFHandler<2, 2> &, const GridData &, std::size_t,
                           const std::array<int, 2> &, Vector<double> &);
  template void project<3>(const DoFHandler<3, 3> &, const GridData &, std::size_t,
                           const std::array<int, 3> &, Vector<double> &);
  template void write_projection<1>(const Triangulation<1, 1> &, unsigned int, const GridData &,
                                    const std::array<int, 1> &, const std::string &,
                                    const std::string &);
  template void write_projection<2>(const Triangulation<2, 2> &, unsigned int, const GridData &,
                                    const std::array<int, 2> &, const std::string &,
                                    const std::string &);
  template void write_projection<3>(const Triangulation<3, 3> &, unsigned int, const GridData &,
                                    const std::array<int, 3> &, const std::string &,
                                    const std::string &);
} // namespace granflow::coupling
