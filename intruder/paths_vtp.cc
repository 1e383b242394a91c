#include "paths_vtp.h"

#include "dem/output_check.h"

#include <fstream>
#include <functional>
#include <iomanip>
#include <stdexcept>

namespace granflow::intruder
{
  void write_paths_vtp(const std::string &file, const std::vector<Trajectory> &trs,
                       const std::vector<PathArray> &extra)
  {
    std::ofstream out(file);
    if (!out)
      throw std::runtime_error("cannot write '" + file + "'");
    std::size_t n_points = 0;
    for (const auto &tr : trs)
      n_points += tr.samples.size();
    out << std::setprecision(12);
    out << "<?xml version=\"1.0\"?>\n<VTKFile type=\"PolyData\" version=\"0.1\" "
           "byte_order=\"LittleEndian\">\n<PolyData>\n<Piece NumberOfPoints=\""
        << n_points << "\" NumberOfVerts=\"0\" NumberOfLines=\"" << trs.size()
        << "\" NumberOfStrips=\"0\" NumberOfPolys=\"0\">\n<PointData Scalars=\"t\">\n";
    const auto point_array = [&](const char *name, const std::function<double(const Sample &)> &f) {
      out << "<DataArray type=\"Float64\" Name=\"" << name << "\" format=\"ascii\">\n";
      for (const auto &tr : trs)
        for (const auto &s : tr.samples)
          out << f(s) << ' ';
      out << "\n</DataArray>\n";
    };
    point_array("t", [](const Sample &s) { return s.t; });
    point_array("u", [](const Sample &s) { return s.v.x; });
    point_array("v", [](const Sample &s) { return s.v.y; });
    point_array("w", [](const Sample &s) { return s.v.z; });
    point_array("speed", [](const Sample &s) { return norm(s.v); });
    point_array("lag", [](const Sample &s) { return norm(s.lag); });
    point_array("z", [](const Sample &s) { return s.x.z; });
    for (const auto &[name, f] : extra)
      {
        out << "<DataArray type=\"Float64\" Name=\"" << name << "\" format=\"ascii\">\n";
        for (std::size_t i = 0; i < trs.size(); ++i)
          for (std::size_t k = 0; k < trs[i].samples.size(); ++k)
            out << f(i, k) << ' ';
        out << "\n</DataArray>\n";
      }
    out << "</PointData>\n<CellData Scalars=\"id\">\n<DataArray type=\"Int32\" Name=\"id\" "
           "format=\"ascii\">\n";
    for (const auto &tr : trs)
      out << tr.id << ' ';
    out << "\n</DataArray>\n<DataArray type=\"Float64\" Name=\"S\" format=\"ascii\">\n";
    for (const auto &tr : trs)
      out << tr.intruder.S << ' ';
    out << "\n</DataArray>\n<DataArray type=\"Float64\" Name=\"D\" format=\"ascii\">\n";
    for (const auto &tr : trs)
      out << tr.intruder.D << ' ';
    out << "\n</DataArray>\n</CellData>\n<Points>\n"
           "<DataArray type=\"Float64\" NumberOfComponents=\"3\" format=\"ascii\">\n";
    for (const auto &tr : trs)
      for (const auto &s : tr.samples)
        out << s.x.x << ' ' << s.x.y << ' ' << s.x.z << '\n';
    out << "</DataArray>\n</Points>\n<Lines>\n"
           "<DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">\n";
    for (std::size_t k = 0; k < n_points; ++k)
      out << k << ' ';
    out << "\n</DataArray>\n<DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">\n";
    std::size_t offset = 0;
    for (const auto &tr : trs)
      out << (offset += tr.samples.size()) << ' ';
    out << "\n</DataArray>\n</Lines>\n</Piece>\n</PolyData>\n</VTKFile>\n";
    close_checked(out, file); // a full disk names the file
  }

  void write_paths_pvd(const std::string &file, const std::string &vtp_file_name)
  {
    std::ofstream pvd(file);
    if (!pvd)
      throw std::runtime_error("cannot write '" + file + "'");
    pvd << "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\">\n"
           "<Collection>\n<DataSet timestep=\"0\" part=\"0\" file=\""
        << vtp_file_name << "\"/>\n</Collection>\n</VTKFile>\n";
    close_checked(pvd, file);
  }
} // namespace granflow::intruder
