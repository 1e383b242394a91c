// Minimal binary (de)serialisation for checkpoints: raw host-order bytes of
// trivially copyable values and vectors, with a running FNV-1a 64 checksum so
// that a truncated or damaged file is refused instead of silently read.
// Checkpoints are meant for restarting on the same kind of machine; the
// header records endianness and type sizes and the reader checks them.
#ifndef GRANFLOW_DEM_BINARY_IO_H
#define GRANFLOW_DEM_BINARY_IO_H

#include <cstdint>
#include <cctype>
#include <cstring>
#include <istream>
#include <ostream>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

namespace granflow::dem
{
class CheckpointError : public std::runtime_error
{
public:
  using std::runtime_error::runtime_error;
};

namespace detail
{
inline std::uint64_t fnv1a(std::uint64_t h, const void *data, std::size_t n)
{
  const auto *b = static_cast<const unsigned char *>(data);
  for (std::size_t i = 0; i < n; ++i)
    {
      h ^= b[i];
      h *= 1099511628211ull;
    }
  return h;
}
constexpr std::uint64_t fnv_offset = 14695981039346656037ull;
} // namespace detail

class BinaryWriter
{
public:
  explicit BinaryWriter(std::ostream &out) : out_(out) {}

  void bytes(const void *data, std::size_t n)
  {
    out_.write(static_cast<const char *>(data), static_cast<std::streamsize>(n));
    if (!out_)
      throw CheckpointError("granflow::dem: checkpoint write failed");
    hash_ = detail::fnv1a(hash_, data, n);
  }
  template <typename T> void value(const T &v)
  {
    static_assert(std::is_trivially_copyable_v<T>);
    bytes(&v, sizeof(T));
  }
  template <typename T> void vector(const std::vector<T> &v)
  {
    static_assert(std::is_trivially_copyable_v<T>);
    value<std::uint64_t>(v.size());
    if (!v.empty())
      bytes(v.data(), v.size() * sizeof(T));
  }
  void string(const std::string &s)
  {
    value<std::uint64_t>(s.size());
    bytes(s.data(), s.size());
  }
  /// Section tag: lets the reader say which part of a file is damaged.
  void tag(const char (&name)[9]) { bytes(name, 8); }
  /// Writes the checksum of everything so far (not itself hashed).
  void checksum()
  {
    const std::uint64_t h = hash_;
    out_.write(reinterpret_cast<const char *>(&h), sizeof(h));
    if (!out_)
      throw CheckpointError("granflow::dem: checkpoint write failed");
  }

private:
  std::ostream &out_;
  std::uint64_t hash_ = detail::fnv_offset;
};

class BinaryReader
{
public:
  BinaryReader(std::istream &in, std::string name) : in_(in), name_(std::move(name)) {}

  void bytes(void *data, std::size_t n)
  {
    in_.read(static_cast<char *>(data), static_cast<std::streamsize>(n));
    if (static_cast<std::size_t>(in_.gcount()) != n)
      fail("file ends early (truncated checkpoint)");
    hash_ = detail::fnv1a(hash_, data, n);
  }
  template <typename T> T value()
  {
    static_assert(std::is_trivially_copyable_v<T>);
    T v;
    bytes(&v, sizeof(T));
    return v;
  }
  template <typename T> void value(T &v) { v = value<T>(); }
  template <typename T> void vector(std::vector<T> &v, std::uint64_t max_size = 1ull << 34)
  {
    static_assert(std::is_trivially_copyable_v<T>);
    const auto n = value<std::uint64_t>();
    if (n > max_size / sizeof(T))
      fail("implausible array length " + std::to_string(n));
    v.resize(n);
    if (n > 0)
      bytes(v.data(), n * sizeof(T));
  }
  std::string string()
  {
    const auto n = value<std::uint64_t>();
    if (n > (1u << 20))
      fail("implausible string length");
    std::string s(n, '\0');
    if (n > 0)
      bytes(s.data(), n);
    return s;
  }
  void tag(const char (&name)[9])
  {
    char got[8];
    bytes(got, 8);
    if (std::memcmp(got, name, 8) != 0)
      {
        std::string found(got, got + 8);
        for (char &c : found)
          if (!std::isprint(static_cast<unsigned char>(c)))
            c = '?';
        fail(std::string("expected section '") + name + "', found '" + found +
             "': a checkpoint of another scene or another version of granflow (restart a "
             "scene from its own checkpoint only)");
      }
  }
  void checksum()
  {
    std::uint64_t stored = 0;
    in_.read(reinterpret_cast<char *>(&stored), sizeof(stored));
    if (in_.gcount() != static_cast<std::streamsize>(sizeof(stored)))
      fail("file ends before its checksum (truncated checkpoint)");
    if (stored != hash_)
      fail("checksum mismatch (damaged checkpoint)");
  }
  [[noreturn]] void fail(const std::string &what) const
  {
    throw CheckpointError("granflow::dem: checkpoint " + name_ + ": " + what);
  }

private:
  std::istream &in_;
  std::string name_;
  std::uint64_t hash_ = detail::fnv_offset;
};
} // namespace granflow::dem

#endif
