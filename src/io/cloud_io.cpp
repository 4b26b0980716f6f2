#include "moire_pcl/io/cloud_io.h"

#include "moire_pcl/common/exceptions.h"
#include "moire_pcl/common/atomic_file.h"

#include <pcl/common/io.h>
#include <pcl/conversions.h>
#include <pcl/io/pcd_io.h>
#include <pcl/io/ply_io.h>

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <set>
#include <string_view>

namespace fs = std::filesystem;

namespace moire_pcl {

CloudFormat cloudFormatFor(const std::string& path) {
  std::string ext = fs::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  if (ext == ".pcd") return CloudFormat::PCD;
  if (ext == ".ply") return CloudFormat::PLY;
  throw ParameterError("cannot write cloud '" + path + "': unknown extension '" + ext +
                       "' (use .pcd for PCD or .ply for PLY)");
}

namespace {
// Runs `write(tmp)` on a temporary file next to `path` (same directory: the rename stays atomic;
// `suffix` keeps the extension PCL's writers look at) and renames it over `path`. No partial file.
template <typename Write>
void writeCloudAtomic(const std::string& path, bool empty, const std::string& suffix, Write write) {
  if (empty) throw IoError("refusing to write an empty cloud to '" + path + "'");
  const std::string tmp = temporaryPathFor(path, suffix);
  int rc = -1;
  try {
    rc = write(tmp);
  } catch (const std::exception& e) {
    std::remove(tmp.c_str());
    throw IoError("cannot write cloud '" + path + "': " + e.what());
  }
  if (rc != 0) {
    std::remove(tmp.c_str());
    throw IoError("cannot write cloud '" + path + "'");
  }
  commitTemporaryFile(tmp, path);
}
}  // namespace

template <typename PointT>
void savePCDAtomic(const std::string& path, const pcl::PointCloud<PointT>& cloud, bool binary) {
  writeCloudAtomic(path, cloud.empty(), ".pcd", [&](const std::string& tmp) {
    pcl::PCDWriter w;
    return binary ? w.writeBinary(tmp, cloud) : w.writeASCII(tmp, cloud);
  });
}

template <typename PointT>
void saveCloudAtomic(const std::string& path, const pcl::PointCloud<PointT>& cloud, bool binary) {
  if (cloudFormatFor(path) == CloudFormat::PCD) return savePCDAtomic(path, cloud, binary);
  writeCloudAtomic(path, cloud.empty(), ".ply",
                   [&](const std::string& tmp) { return pcl::io::savePLYFile(tmp, cloud, binary); });
}

namespace {

// PCL's reader trusts its header: a negative COUNT, a WIDTH x HEIGHT that wraps in 32 bits or a
// size larger than the file crash it or make it allocate gigabytes before it notices. So every
// field is checked here, against the file's size, before PCL sees the file.
constexpr std::uint64_t kMaxPointBytes = 1 << 20;              // one point (descriptors included)
constexpr std::uint64_t kMaxDataBytes = (1ull << 31) - 1;      // PCL sizes its buffer in 32-bit ints
constexpr std::uint64_t kMaxLzfRatio = 88;                     // LZF: at most 264 bytes out of 3 in

enum class PCDData { Ascii = 0, Binary = 1, Compressed = 2 };  // PCL's data_type codes

struct PCDField {
  std::string name;
  int size = 4;
  char type = 'F';
  std::uint64_t count = 1;
};

struct PCDHeader {
  std::vector<PCDField> fields;
  std::uint64_t width = 0, height = 0, points = 0, point_step = 0;
  PCDData data = PCDData::Ascii;
  std::uint64_t data_offset = 0;  // first byte after the DATA line
};

// A decimal integer, no sign, at most `max` (no wrap-around as in "WIDTH -1").
bool parseCount(const std::string& s, std::uint64_t max, std::uint64_t& v) {
  if (s.empty() || !std::isdigit(static_cast<unsigned char>(s[0]))) return false;
  const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
  return r.ec == std::errc() && r.ptr == s.data() + s.size() && v <= max;
}

// A value as PCL's ASCII reader would read it, or false where it would silently read something
// else (0 for "xx", 1 for "1.5" in an integer field, a wrapped value for "-1" in an unsigned one).
bool validValue(std::string_view token, const PCDField& f) {
  const char* b = token.data();
  const char* e = b + token.size();
  if (b != e && *b == '+') {
    if (++b != e && *b == '-') return false;
  }
  if (f.type == 'F') {  // from_chars takes "nan" (as PCL writes it) and "inf" too
    double v = 0;
    const auto r = std::from_chars(b, e, v, std::chars_format::general);
    if (r.ec != std::errc() || r.ptr != e) return false;
    return f.size == 8 || !std::isfinite(v) || std::abs(v) <= std::numeric_limits<float>::max();
  }
  const int bits = 8 * f.size;
  if (f.type == 'U' || f.type == 'B') {
    std::uint64_t v = 0;
    const auto r = std::from_chars(b, e, v);
    if (r.ec != std::errc() || r.ptr != e) return false;
    return f.type == 'B' ? v <= 1 : bits == 64 || v < (std::uint64_t(1) << bits);
  }
  std::int64_t v = 0;
  const auto r = std::from_chars(b, e, v);
  if (r.ec != std::errc() || r.ptr != e) return false;
  return bits == 64 || (v >= -(std::int64_t(1) << (bits - 1)) && v < (std::int64_t(1) << (bits - 1)));
}

// Split at the characters PCL splits at, so that both see the same tokens (views into `line`).
void tokens(const std::string& line, std::vector<std::string_view>& t) {
  t.clear();
  const std::string_view l(line);
  std::size_t i = 0;
  while ((i = l.find_first_not_of(" \t\r", i)) != std::string_view::npos) {
    const std::size_t j = std::min(l.find_first_of(" \t\r", i), l.size());
    t.push_back(l.substr(i, j - i));
    i = j;
  }
}
std::vector<std::string> tokens(const std::string& line) {
  std::vector<std::string_view> v;
  tokens(line, v);
  return {v.begin(), v.end()};
}

bool finiteNumber(const std::string& s) {
  double v = 0;
  const char* b = s.data() + (!s.empty() && s[0] == '+');
  const auto r = std::from_chars(b, s.data() + s.size(), v, std::chars_format::general);
  return r.ec == std::errc() && r.ptr == s.data() + s.size() && std::isfinite(v);
}

// PCL's reader does not stop at DATA: it skips empty lines and comments and reads on any line
// that starts, once trimmed, with a header keyword (a prefix compare: "FIELDSx" is FIELDS), which
// replaces the fields, sizes or data offset it read before while its buffer keeps the size of the
// first header. It then read past that buffer (SIGSEGV; found by fuzz/fuzz_pcd). The data must not
// begin so. (A line of blanks or anything else ends its header.)
template <typename Fail>
void checkNoHeaderAfterData(std::istream& f, const Fail& fail) {
  static const char* const keywords[] = {"VERSION", "FIELDS", "COLUMNS", "SIZE",   "TYPE", "COUNT",
                                         "WIDTH",   "HEIGHT", "VIEWPOINT", "POINTS", "DATA"};
  for (int c; (c = f.get()) != EOF;) {
    if (c == '\n') continue;  // an empty line
    while (c != EOF && c != '\n' && std::isspace(c)) c = f.get();
    if (c == EOF || c == '\n') return;  // a line of blanks
    if (c == '#') {
      f.ignore(std::numeric_limits<std::streamsize>::max(), '\n');
      continue;
    }
    char start[10] = {static_cast<char>(c)};
    f.read(start + 1, 8);
    const std::string_view line(start, 1 + static_cast<std::size_t>(f.gcount()));
    for (const char* k : keywords)
      if (line.substr(0, std::strlen(k)) == k)
        throw fail(std::string("the data begin with a line PCL reads as header line ") + k + " (after DATA)");
    return;
  }
}

PCDHeader readPCDHeader(const std::string& path, std::istream& f) {
  auto fail = [&](const std::string& why) { return IoError("cannot read cloud '" + path + "': " + why); };
  // The keys in the order the PCD format prescribes; COUNT and VIEWPOINT may be left out.
  static const std::vector<std::string> order = {"VERSION", "FIELDS", "SIZE",      "TYPE",   "COUNT",
                                                 "WIDTH",   "HEIGHT", "VIEWPOINT", "POINTS", "DATA"};
  PCDHeader h;
  std::set<std::string> seen;
  std::size_t next = 0;  // index into `order` of the earliest key still allowed
  std::string line;
  // The header is a few hundred bytes; a "line" of more than 4 KiB is binary junk.
  for (int n = 0; n < 64 && std::getline(f, line) && line.size() < 4096; ++n) {
    const std::vector<std::string> t = tokens(line);
    // PCL skips an empty line but ends its header at a line of blanks, then reads a cloud of
    // nothing (SIGSEGV, found by fuzz/fuzz_pcd).
    if (t.empty() && !line.empty())
      throw fail("header line " + std::to_string(n + 1) + " holds only blanks (PCL's reader ends the header there)");
    if (t.empty() || t[0][0] == '#') continue;
    const std::string key = t[0] == "COLUMNS" ? "FIELDS" : t[0];  // COLUMNS: PCD 0.5
    const auto at = std::find(order.begin(), order.end(), key);
    if (at == order.end())
      throw IoError("cloud '" + path + "' is not a PCD file (unexpected header line '" + line.substr(0, 40) + "')");
    const std::size_t k = static_cast<std::size_t>(at - order.begin());
    if (seen.count(key)) throw fail("header line " + key + " appears twice");
    if (k < next) throw fail("header line " + key + " is out of order (the PCD order is VERSION FIELDS SIZE TYPE COUNT "
                             "WIDTH HEIGHT VIEWPOINT POINTS DATA)");
    seen.insert(key);
    next = k + 1;
    const std::vector<std::string> v(t.begin() + 1, t.end());
    const std::size_t nf = h.fields.size();
    auto perField = [&](const char* what) {
      if (v.size() != nf)
        throw fail(std::string(what) + " has " + std::to_string(v.size()) + " entries for " + std::to_string(nf) +
                   " FIELDS");
    };
    if (key == "VERSION") {
      static const std::set<std::string> versions = {"0.5", ".5", "0.6", ".6", "0.7", ".7"};
      if (v.size() != 1 || !versions.count(v[0]))
        throw fail("unsupported VERSION '" + (v.empty() ? std::string() : v[0]) + "' (0.5 to 0.7)");
    } else if (key == "FIELDS") {
      if (v.empty()) throw fail("FIELDS names no field");
      std::set<std::string> names;
      for (const auto& name : v) {
        if (name != "_" && !names.insert(name).second) throw fail("field '" + name + "' appears twice");
        h.fields.push_back({name});
      }
      if (!names.count("x") || !names.count("y") || !names.count("z"))
        throw IoError("cloud '" + path + "' has no x, y, z fields");
    } else if (key == "SIZE") {
      perField("SIZE");
      for (std::size_t i = 0; i < nf; ++i) {
        std::uint64_t s = 0;
        if (!parseCount(v[i], 8, s) || (s != 1 && s != 2 && s != 4 && s != 8))
          throw fail("SIZE of field '" + h.fields[i].name + "' is '" + v[i] + "' (1, 2, 4 or 8)");
        h.fields[i].size = static_cast<int>(s);
      }
    } else if (key == "TYPE") {
      perField("TYPE");
      for (std::size_t i = 0; i < nf; ++i) {
        PCDField& fi = h.fields[i];
        const char type = static_cast<char>(std::toupper(static_cast<unsigned char>(v[i][0])));
        if (v[i].size() != 1 || pcl::getFieldType(fi.size, type) < 0)
          throw fail("TYPE '" + v[i] + "' of field '" + fi.name + "' does not exist with SIZE " +
                     std::to_string(fi.size));
        fi.type = type;
      }
    } else if (key == "COUNT") {
      perField("COUNT");
      for (std::size_t i = 0; i < nf; ++i)
        if (!parseCount(v[i], kMaxPointBytes, h.fields[i].count) || h.fields[i].count < 1)
          throw fail("COUNT of field '" + h.fields[i].name + "' is '" + v[i] + "' (1 to " +
                     std::to_string(kMaxPointBytes) + ")");
    } else if (key == "WIDTH" || key == "HEIGHT" || key == "POINTS") {
      std::uint64_t x = 0;
      if (v.size() != 1 || !parseCount(v[0], std::numeric_limits<std::uint32_t>::max(), x))
        throw fail(key + " is '" + (v.empty() ? std::string() : v[0]) + "' (a count below 2^32)");
      (key == "WIDTH" ? h.width : key == "HEIGHT" ? h.height : h.points) = x;
    } else if (key == "VIEWPOINT") {
      if (v.size() != 7 || !std::all_of(v.begin(), v.end(), finiteNumber))
        throw fail("VIEWPOINT needs 7 finite numbers (tx ty tz qw qx qy qz)");
    } else if (key == "DATA") {
      if (v.size() != 1 || (v[0] != "ascii" && v[0] != "binary" && v[0] != "binary_compressed"))
        throw fail("DATA is '" + (v.empty() ? std::string() : v[0]) + "' (ascii, binary or binary_compressed)");
      h.data = v[0] == "ascii" ? PCDData::Ascii : v[0] == "binary" ? PCDData::Binary : PCDData::Compressed;
      for (const auto& required : order)
        if (!seen.count(required) && required != "COUNT" && required != "VIEWPOINT")
          throw fail("header line " + required + " is missing");
      const auto pos = f.tellg();
      h.data_offset = pos < 0 ? std::numeric_limits<std::uint64_t>::max() : static_cast<std::uint64_t>(pos);
      checkNoHeaderAfterData(f, fail);
      f.clear();
      f.seekg(pos);
      for (const auto& fi : h.fields) h.point_step += fi.size * fi.count;
      if (h.point_step > kMaxPointBytes)
        throw fail("one point takes " + std::to_string(h.point_step) + " bytes, more than " +
                   std::to_string(kMaxPointBytes));
      return h;
    }
  }
  throw IoError("cloud '" + path + "' is not a PCD file (no complete header)");
}

// The header's claims against each other and against the file, then the ASCII body token by
// token (PCL reads junk as 0 and a short line as a point of zeros).
PCDHeader checkPCDFile(const std::string& path, const std::vector<pcl::PCLPointField>& wanted) {
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);
  if (ec || !fs::exists(st)) throw IoError("cannot open cloud '" + path + "': no such file");
  if (!fs::is_regular_file(st)) throw IoError("cannot open cloud '" + path + "': not a file");
  const std::uint64_t bytes = fs::file_size(path, ec);
  if (ec) throw IoError("cannot open cloud '" + path + "': " + ec.message());
  if (bytes == 0) throw IoError("cloud '" + path + "' is empty (0 bytes)");
  std::ifstream f(path, std::ios::binary);
  if (!f) throw IoError("cannot open cloud '" + path + "'");
  const PCDHeader h = readPCDHeader(path, f);
  auto fail = [&](const std::string& why) { return IoError("cannot read cloud '" + path + "': " + why); };

  // PCL multiplies these in 32 bits; here the product is exact.
  if (h.width * h.height != h.points)
    throw fail("WIDTH x HEIGHT = " + std::to_string(h.width) + " x " + std::to_string(h.height) + " = " +
               std::to_string(h.width * h.height) + ", but POINTS is " + std::to_string(h.points));
  if (h.points == 0) throw IoError("cloud '" + path + "' has no points");
  if (h.points > kMaxDataBytes / h.point_step)
    throw fail(std::to_string(h.points) + " points of " + std::to_string(h.point_step) + " bytes are more than the " +
               std::to_string(kMaxDataBytes) + " bytes a PCL cloud holds");
  // Fields the point type has must have its types, or PCL leaves them 0 without a word.
  for (const auto& w : wanted)
    for (const auto& fi : h.fields)
      if (fi.name == w.name && (pcl::getFieldType(fi.size, fi.type) != w.datatype || fi.count != w.count))
        throw fail("field '" + fi.name + "' is SIZE " + std::to_string(fi.size) + " TYPE " + fi.type + " COUNT " +
                   std::to_string(fi.count) + "; it must be SIZE " + std::to_string(pcl::getFieldSize(w.datatype)) +
                   " TYPE " + pcl::getFieldType(w.datatype) + " COUNT " + std::to_string(w.count));

  const std::uint64_t data_bytes = h.points * h.point_step;
  const std::uint64_t left = h.data_offset <= bytes ? bytes - h.data_offset : 0;
  if (h.data == PCDData::Binary) {
    if (left < data_bytes)
      throw fail("truncated or corrupt data: the header promises " + std::to_string(data_bytes) +
                 " bytes of points, the file holds " + std::to_string(left));
  } else if (h.data == PCDData::Compressed) {
    unsigned char sizes[8] = {};
    if (left < 8 || !f.read(reinterpret_cast<char*>(sizes), 8))
      throw fail("truncated or corrupt data: no compressed sizes after DATA");
    auto u32 = [&](int i) {
      return std::uint64_t(sizes[i]) | std::uint64_t(sizes[i + 1]) << 8 | std::uint64_t(sizes[i + 2]) << 16 |
             std::uint64_t(sizes[i + 3]) << 24;
    };
    const std::uint64_t packed = u32(0), unpacked = u32(4);  // PCD stores them little-endian
    if (unpacked != data_bytes)
      throw fail("corrupt compressed data: " + std::to_string(unpacked) + " bytes unpacked, the header needs " +
                 std::to_string(data_bytes));
    if (packed == 0 || packed > left - 8)
      throw fail("truncated or corrupt data: " + std::to_string(packed) + " compressed bytes claimed, " +
                 std::to_string(left - 8) + " in the file");
    if (unpacked > packed * kMaxLzfRatio)
      throw fail("corrupt compressed data: " + std::to_string(packed) + " bytes cannot unpack to " +
                 std::to_string(unpacked));
  } else {
    std::uint64_t values = 0;
    for (const auto& fi : h.fields) values += fi.count;
    // Each value takes at least one character and a separator: a quick bound before the scan.
    if (left < h.points * (2 * values) - 1)
      throw fail("truncated or corrupt data: " + std::to_string(h.points) + " points cannot fit in " +
                 std::to_string(left) + " bytes");
    std::vector<const PCDField*> of_value;
    for (const auto& fi : h.fields)
      for (std::uint64_t c = 0; c < fi.count; ++c) of_value.push_back(&fi);
    std::uint64_t read = 0;
    std::string line;
    std::vector<std::string_view> t;
    while (std::getline(f, line)) {
      if (line.empty()) continue;  // as PCL does
      tokens(line, t);
      if (read == h.points) {
        if (!t.empty()) throw fail("more points than the header's POINTS " + std::to_string(h.points));
        continue;
      }
      ++read;
      if (t.size() != values)
        throw fail("point " + std::to_string(read) + " has " + std::to_string(t.size()) + " values, the header needs " +
                   std::to_string(values));
      for (std::size_t i = 0; i < t.size(); ++i) {
        const PCDField& fi = *of_value[i];
        if (!validValue(t[i], fi))
          throw fail("point " + std::to_string(read) + ": '" + std::string(t[i].substr(0, 32)) +
                     "' is not a number for field '" + fi.name + "' (TYPE " + fi.type + " SIZE " +
                     std::to_string(fi.size) + ")");
      }
    }
    if (read < h.points)
      throw fail("truncated or corrupt data: " + std::to_string(read) + " of " + std::to_string(h.points) + " points");
  }
  return h;
}

}  // namespace

template <typename PointT>
typename pcl::PointCloud<PointT>::Ptr loadPCD(const std::string& path) {
  const PCDHeader h = checkPCDFile(path, pcl::getFields<PointT>());
  typename pcl::PointCloud<PointT>::Ptr c(new pcl::PointCloud<PointT>);
  try {
    // What PCDReader::read<PointT> does, with PCL's own reading of the header compared with the
    // one checked above before the blob becomes points.
    pcl::PCDReader reader;
    pcl::PCLPointCloud2 blob;
    int version = 0;
    if (reader.read(path, blob, c->sensor_origin_, c->sensor_orientation_, version) != 0)
      throw IoError("cannot read cloud '" + path + "': truncated or corrupt data");
    if (blob.width != h.width || blob.height != h.height || blob.point_step != h.point_step ||
        blob.fields.size() != h.fields.size() || blob.data.size() != h.points * h.point_step)
      throw IoError("cannot read cloud '" + path + "': PCL reads its header differently");
    pcl::fromPCLPointCloud2(blob, *c);
    if (c->size() != h.points) throw IoError("cannot read cloud '" + path + "': truncated or corrupt data");
  } catch (const IoError&) {
    throw;
  } catch (const std::exception& e) {
    throw IoError("cannot read cloud '" + path + "': " + e.what());
  }
  return c;
}

template <typename PointT>
cv::Mat depthImage(const pcl::PointCloud<PointT>& cloud) {
  const int H = static_cast<int>(cloud.height), W = static_cast<int>(cloud.width);
  cv::Mat d(H, W, CV_32F);
  for (int v = 0; v < H; ++v)
    for (int u = 0; u < W; ++u) d.at<float>(v, u) = cloud.points[static_cast<size_t>(v) * W + u].z;
  return d;
}

#define MOIRE_INSTANTIATE_CLOUD_IO(T)                                                        \
  template void saveCloudAtomic<T>(const std::string&, const pcl::PointCloud<T>&, bool);     \
  template void savePCDAtomic<T>(const std::string&, const pcl::PointCloud<T>&, bool);       \
  template pcl::PointCloud<T>::Ptr loadPCD<T>(const std::string&);                           \
  template cv::Mat depthImage<T>(const pcl::PointCloud<T>&);
MOIRE_INSTANTIATE_CLOUD_IO(pcl::PointXYZ)
MOIRE_INSTANTIATE_CLOUD_IO(pcl::PointXYZI)

}  // namespace moire_pcl
