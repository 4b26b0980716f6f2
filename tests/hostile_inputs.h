#pragma once
// The hostile-input battery (issue 13): PCD files that crashed PCL's reader, made it allocate
// without bound, or were read as something they are not.
#include <cstdint>
#include <ostream>
#include <string>
#include <vector>

namespace moire_pcl::test {

struct HostileInput {
  std::string name;     ///< file stem and gtest case name
  std::string content;  ///< the file's bytes
  std::string why;      ///< a fragment the error message must contain
  bool xyzi = false;    ///< read as pcl::PointXYZI (else pcl::PointXYZ)
};

// gtest prints a case by its name.
inline void PrintTo(const HostileInput& in, std::ostream* os) { *os << in.name; }

inline std::string le32(std::uint32_t v) {
  return {static_cast<char>(v & 0xff), static_cast<char>(v >> 8 & 0xff), static_cast<char>(v >> 16 & 0xff),
          static_cast<char>(v >> 24 & 0xff)};
}

inline std::string repeat(const std::string& s, std::size_t n) {
  std::string out;
  out.reserve(s.size() * n);
  for (std::size_t i = 0; i < n; ++i) out += s;
  return out;
}

/// PCD files loadPCD must refuse with an IoError, fast, without PCL ever seeing them.
inline std::vector<HostileInput> hostilePCDs() {
  const std::string v = "VERSION .7\n", xyz = v + "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n";
  const std::string vp = "VIEWPOINT 0 0 0 1 0 0 0\n";
  auto dims = [&](const std::string& w, const std::string& h, const std::string& n) {
    return "WIDTH " + w + "\nHEIGHT " + h + "\n" + vp + "POINTS " + n + "\n";
  };
  const std::string zeros1k(1024, '\0'), lines1k = repeat("1 2 3\n", 170);
  std::string noise(40, '\0');  // not an LZF stream
  for (std::size_t i = 0; i < noise.size(); ++i) noise[i] = static_cast<char>((i * 151 + 7) % 256);
  return {
      // The five crashes of issue 13 (SIGSEGV or heap overflow inside PCL's reader).
      {"count_negative",
       v + "FIELDS x y z intensity\nSIZE 4 4 4 4\nTYPE F F F F\nCOUNT -1 1 1 1\n" + dims("4", "1", "4") + "DATA binary\n" +
           std::string(64, '\0'),
       "COUNT of field 'x'"},
      {"width_height_wrap_to_zero_binary", xyz + dims("65536", "65536", "0") + "DATA binary\n" + zeros1k,
       "WIDTH x HEIGHT"},
      {"width_height_wrap_to_zero_ascii", xyz + dims("65536", "65536", "0") + "DATA ascii\n" + lines1k, "WIDTH x HEIGHT"},
      {"width_height_wrap_to_points", xyz + dims("65537", "65536", "65536") + "DATA binary\n" + std::string(65536 * 12, '\0'),
       "WIDTH x HEIGHT"},
      {"compressed_sizes_zero", xyz + dims("4", "1", "4") + "DATA binary_compressed\n" + std::string(8 + 48, '\0'),
       "compressed"},
      // Compressed sizes that cannot be true.
      {"compressed_beyond_the_file", xyz + dims("4", "1", "4") + "DATA binary_compressed\n" + le32(1000) + le32(48) + noise,
       "compressed bytes claimed"},
      {"compressed_unpacked_size_wrong", xyz + dims("4", "1", "4") + "DATA binary_compressed\n" + le32(40) + le32(4800) + noise,
       "bytes unpacked"},
      {"compressed_ratio_impossible",
       xyz + dims("100000000", "1", "100000000") + "DATA binary_compressed\n" + le32(10) + le32(1200000000) + noise,
       "cannot unpack"},
      {"compressed_not_lzf", xyz + dims("4", "1", "4") + "DATA binary_compressed\n" + le32(40) + le32(48) + noise,
       "cannot read"},
      // Oversize claims: PCL allocated for them before anything compared them with the file.
      {"oversize_binary", xyz + dims("100000000", "1", "100000000") + "DATA binary\n" + zeros1k, "the file holds 1024"},
      {"oversize_ascii", xyz + dims("100000000", "1", "100000000") + "DATA ascii\n" + lines1k, "cannot fit"},
      {"oversize_points", xyz + dims("65535", "65537", "4294967295") + "DATA binary\n" + zeros1k, "a PCL cloud holds"},
      {"oversize_point", v + "FIELDS x y z h\nSIZE 4 4 4 4\nTYPE F F F F\nCOUNT 1 1 1 1048576\n" + dims("2", "1", "2") +
                             "DATA binary\n" + zeros1k,
       "one point takes"},
      // ASCII bodies that PCL reads as points of zeros.
      {"ascii_junk", xyz + dims("2", "1", "2") + "DATA ascii\nxx yy zz\nxx yy zz\n", "'xx' is not a number"},
      {"ascii_number_with_junk", xyz + dims("2", "1", "2") + "DATA ascii\n1 2 3abc\n4 5 6\n", "'3abc' is not a number"},
      {"ascii_hex", xyz + dims("1", "1", "1") + "DATA ascii\n0x10 2 3\n", "'0x10' is not a number"},
      {"ascii_short_line", xyz + dims("2", "1", "2") + "DATA ascii\n1     2\n4 5 6\n", "point 1 has 2 values"},
      {"ascii_long_line", xyz + dims("2", "1", "2") + "DATA ascii\n1 2 3 4\n4 5 6\n", "point 1 has 4 values"},
      {"ascii_blank_point", xyz + dims("2", "1", "2") + "DATA ascii\n1 2 3\n \n4 5 6\n", "point 2 has 0 values"},
      {"ascii_more_points", xyz + dims("1", "1", "1") + "DATA ascii\n1 2 3\n4 5 6\n", "more points"},
      {"ascii_float_overflow", xyz + dims("1", "1", "1") + "DATA ascii\n1e300 2 3\n", "'1e300' is not a number"},
      // Header fields, one at a time.
      {"version_missing", "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\n" + dims("1", "1", "1") + "DATA ascii\n1 2 3\n", "VERSION"},
      {"version_unknown", "VERSION 9.1\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\n" + dims("1", "1", "1") + "DATA ascii\n1 2 3\n",
       "VERSION '9.1'"},
      {"size_invalid", v + "FIELDS x y z\nSIZE 4 4 3\nTYPE F F F\n" + dims("1", "1", "1") + "DATA ascii\n1 2 3\n",
       "SIZE of field 'z'"},
      {"type_invalid", v + "FIELDS x y z\nSIZE 4 4 4\nTYPE F F Q\n" + dims("1", "1", "1") + "DATA ascii\n1 2 3\n",
       "TYPE 'Q'"},
      {"type_float_of_two_bytes", v + "FIELDS x y z\nSIZE 4 4 2\nTYPE F F F\n" + dims("1", "1", "1") + "DATA ascii\n1 2 3\n",
       "TYPE 'F' of field 'z' does not exist with SIZE 2"},
      {"x_is_double", v + "FIELDS x y z\nSIZE 8 4 4\nTYPE F F F\n" + dims("1", "1", "1") + "DATA ascii\n1 2 3\n",
       "field 'x' is SIZE 8 TYPE F"},
      {"x_is_integer", v + "FIELDS x y z\nSIZE 4 4 4\nTYPE I F F\n" + dims("1", "1", "1") + "DATA ascii\n1 2 3\n",
       "field 'x' is SIZE 4 TYPE I"},
      {"z_counts_two", v + "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 2\n" + dims("1", "1", "1") + "DATA ascii\n1 2 3 4\n",
       "field 'z' is SIZE 4 TYPE F COUNT 2"},
      {"intensity_is_a_byte",
       v + "FIELDS x y z intensity\nSIZE 4 4 4 1\nTYPE F F F U\n" + dims("1", "1", "1") + "DATA ascii\n1 2 3 200\n",
       "field 'intensity' is SIZE 1 TYPE U", true},
      {"field_twice", v + "FIELDS x y z x\nSIZE 4 4 4 4\nTYPE F F F F\n" + dims("1", "1", "1") + "DATA ascii\n1 2 3 4\n",
       "field 'x' appears twice"},
      {"width_negative", xyz + dims("-1", "1", "1") + "DATA ascii\n1 2 3\n", "WIDTH is '-1'"},
      {"width_not_a_number", xyz + dims("1x", "1", "1") + "DATA ascii\n1 2 3\n", "WIDTH is '1x'"},
      {"points_missing", xyz + "WIDTH 1\nHEIGHT 1\n" + vp + "DATA ascii\n1 2 3\n", "POINTS is missing"},
      {"points_before_width", xyz + "POINTS 1\nWIDTH 1\nHEIGHT 1\nDATA ascii\n1 2 3\n", "out of order"},
      {"data_unknown", xyz + dims("1", "1", "1") + "DATA binary_lzma\n" + std::string(12, '\0'), "DATA is 'binary_lzma'"},
      {"viewpoint_not_finite", xyz + "WIDTH 1\nHEIGHT 1\nVIEWPOINT 0 0 inf 1 0 0 0\nPOINTS 1\nDATA ascii\n1 2 3\n",
       "VIEWPOINT"},
  };
}

}  // namespace moire_pcl::test
