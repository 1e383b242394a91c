#include "dem/particle_vtu.h"

#include "dem/output_check.h"

#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iomanip>
#include <stdexcept>
#include <type_traits>
#include <vector>

namespace granflow::dem
{
namespace
{
// Little-endian bytes of one value, whatever the host's byte order.
template <typename T>
void append_le(std::vector<unsigned char> &bytes, T value)
{
  static_assert(std::is_arithmetic_v<T>);
  using U = std::conditional_t<sizeof(T) == 8, std::uint64_t,
                               std::conditional_t<sizeof(T) == 4, std::uint32_t,
                                                  std::conditional_t<sizeof(T) == 2, std::uint16_t,
                                                                     std::uint8_t>>>;
  static_assert(sizeof(U) == sizeof(T));
  U u;
  std::memcpy(&u, &value, sizeof(T));
  for (std::size_t b = 0; b < sizeof(T); ++b)
    bytes.push_back(static_cast<unsigned char>((static_cast<std::uint64_t>(u) >> (8 * b)) & 0xffu));
}

void write_base64(std::ostream &out, const std::vector<unsigned char> &in)
{
  static const char table[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string s;
  s.reserve((in.size() + 2) / 3 * 4);
  std::size_t i = 0;
  for (; i + 2 < in.size(); i += 3)
    {
      const std::uint32_t v = (std::uint32_t(in[i]) << 16) | (std::uint32_t(in[i + 1]) << 8) | in[i + 2];
      s += table[(v >> 18) & 63];
      s += table[(v >> 12) & 63];
      s += table[(v >> 6) & 63];
      s += table[v & 63];
    }
  if (i < in.size())
    {
      const bool two = i + 1 < in.size();
      const std::uint32_t v = (std::uint32_t(in[i]) << 16) | (two ? std::uint32_t(in[i + 1]) << 8 : 0u);
      s += table[(v >> 18) & 63];
      s += table[(v >> 12) & 63];
      s += two ? table[(v >> 6) & 63] : '=';
      s += '=';
    }
  out << s;
}

// One DataArray in either format. `values(emit)` calls emit(x) for every
// number in order; `per_line` numbers per ascii line.
class ArrayWriter
{
public:
  ArrayWriter(std::ostream &out, VtuFormat format) : out_(out), format_(format) {}

  template <typename T, typename Values>
  void array(const char *type, const char *name, unsigned int components, std::size_t n_values,
             Values values)
  {
    out_ << "<DataArray type=\"" << type << '"';
    if (name)
      out_ << " Name=\"" << name << '"';
    if (components > 1)
      out_ << " NumberOfComponents=\"" << components << '"';
    if (format_ == VtuFormat::ascii)
      {
        out_ << " format=\"ascii\">\n";
        unsigned int k = 0;
        values([&](T x) {
          if constexpr (sizeof(T) == 1)
            out_ << int(x);
          else
            out_ << x;
          out_ << (++k % components == 0 ? '\n' : ' ');
        });
      }
    else
      {
        out_ << " format=\"binary\">\n";
        bytes_.clear();
        const std::uint64_t n_bytes = n_values * sizeof(T);
        if (n_bytes > 0xffffffffu)
          throw std::runtime_error("granflow::dem: a VTU array of more than 4 GiB");
        bytes_.reserve(4 + n_bytes);
        append_le<std::uint32_t>(bytes_, static_cast<std::uint32_t>(n_bytes));
        values([&](T x) { append_le<T>(bytes_, x); });
        write_base64(out_, bytes_);
        out_ << '\n';
      }
    out_ << "</DataArray>\n";
  }

private:
  std::ostream &out_;
  VtuFormat format_;
  std::vector<unsigned char> bytes_;
};
} // namespace

void write_particles_vtu(const std::string &path, const ParticleState &p, VtuFormat format)
{
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary);
    if (!out)
      throw std::runtime_error("granflow::dem: cannot write '" + tmp + "'");
    out << std::setprecision(9);
    const std::size_t n = p.size();
    out << "<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"0.1\" "
           "byte_order=\"LittleEndian\""
        << (format == VtuFormat::binary ? " header_type=\"UInt32\"" : "")
        << ">\n<UnstructuredGrid>\n<Piece NumberOfPoints=\"" << n << "\" NumberOfCells=\"" << n
        << "\">\n<Points>\n";
    ArrayWriter w(out, format);
    auto vectors = [&](const char *name, const std::vector<Vec3> &v) {
      w.array<double>("Float64", name, 3, 3 * v.size(), [&](auto emit) {
        for (const Vec3 &a : v)
          emit(a.x), emit(a.y), emit(a.z);
      });
    };
    vectors(nullptr, p.position);
    out << "</Points>\n<Cells>\n";
    w.array<std::int64_t>("Int64", "connectivity", 1, n, [&](auto emit) {
      for (std::size_t i = 0; i < n; ++i)
        emit(static_cast<std::int64_t>(i));
    });
    w.array<std::int64_t>("Int64", "offsets", 1, n, [&](auto emit) {
      for (std::size_t i = 0; i < n; ++i)
        emit(static_cast<std::int64_t>(i + 1));
    });
    w.array<std::uint8_t>("UInt8", "types", 1, n, [&](auto emit) {
      for (std::size_t i = 0; i < n; ++i)
        emit(std::uint8_t(1));
    });
    out << "</Cells>\n<PointData Scalars=\"radius\" Vectors=\"velocity\">\n";
    w.array<double>("Float64", "radius", 1, n, [&](auto emit) {
      for (double r : p.radius)
        emit(r);
    });
    vectors("velocity", p.velocity);
    vectors("angular_velocity", p.angular_velocity);
    w.array<std::int32_t>("Int32", "species", 1, n, [&](auto emit) {
      for (auto s : p.species)
        emit(static_cast<std::int32_t>(s));
    });
    w.array<std::int32_t>("Int32", "fixed", 1, n, [&](auto emit) {
      for (auto f : p.fixed)
        emit(static_cast<std::int32_t>(f));
    });
    w.array<std::int64_t>("Int64", "id", 1, n, [&](auto emit) {
      for (auto i : p.id)
        emit(static_cast<std::int64_t>(i));
    });
    out << "</PointData>\n</Piece>\n</UnstructuredGrid>\n</VTKFile>\n";
    close_checked(out, tmp); // a full disk may fail only at the close
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0)
    throw std::runtime_error("granflow::dem: cannot rename '" + tmp + "' to '" + path + "'");
}
} // namespace granflow::dem
