#pragma once
// The hostile-input battery (issue 13): PCD files and rig files that crashed PCL's reader, made
// it or the rig allocate without bound, or were read as something they are not. One list for the
// gtest cases (test_io_robustness, test_rig_file) and for make_hostile_inputs, which writes the
// files for the command-line cases in CMakeLists.txt.
#include <cstdint>
#include <ostream>
#include <regex>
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
      // Found by fuzz/fuzz_pcd: PCL's reader reads on after DATA, takes a line that starts with a
      // header keyword as one, and then reads past its buffer (SIGSEGV); it ends its header at a
      // line of blanks and reads a cloud of nothing (SIGSEGV).
      {"header_line_after_data", xyz + dims("4", "1", "4") + "DATA binary\nCOUNT 1 1 50000000\n" + std::string(48, '\0'),
       "the data begin with a line PCL reads as header line COUNT"},
      {"header_blank_line", " \n" + xyz + dims("4", "1", "4") + "DATA binary\n" + std::string(48, '\0'),
       "header line 1 holds only blanks"},
      {"header_line_after_data_comment",
       xyz + dims("1", "1", "1") + "DATA binary\n\n# a comment\n \tFIELDSx y\n" + std::string(12, '\0'),
       "the data begin with a line PCL reads as header line FIELDS"},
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

/// A complete rig file, as a user would write it by hand (valid).
inline const char* kHandWrittenRig = R"(%YAML:1.0
---
units: mm
image_width: 640
image_height: 480
M1: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 800., 0., 319.5, 0., 800., 239.5, 0., 0., 1. ]
D1: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ 0., 0., 0., 0., 0. ]
M2: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 800., 0., 319.5, 0., 800., 239.5, 0., 0., 1. ]
D2: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ 0., 0., 0., 0., 0. ]
R: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 1., 0., 0., 0., 1., 0., 0., 0., 1. ]
T: !!opencv-matrix
   rows: 3
   cols: 1
   dt: d
   data: [ -13., 0., 0. ]
projector_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 700., 0., 840., 0., 700., 383.5, 0., 0., 1. ]
projector_R: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 1., 0., 0., 0., 1., 0., 0., 0., 1. ]
projector_T: !!opencv-matrix
   rows: 3
   cols: 1
   dt: d
   data: [ -262., 0., 0. ]
projector_width: 1024
projector_height: 768
pattern_type: stripes
pattern_period: 89.1
pattern_duty: 0.5
pattern_offset: 12.
pattern_steps: 4
reference_plane: [ 0., 0., -1., 550. ]
)";

/// `text` with the whole entry of `key` (its line and any indented continuation lines) replaced.
inline std::string withRigLine(const std::string& text, const std::string& key, const std::string& replacement) {
  const std::regex re("(^|\\n)" + key + ":[^\\n]*(\\n   [^\\n]*)*");
  return std::regex_replace(text, re, replacement.empty() ? std::string("$1") : "$1" + replacement,
                            std::regex_constants::format_first_only);
}

struct HostileRig {
  std::string name;                                         ///< file stem and gtest case name
  std::vector<std::pair<std::string, std::string>> lines;  ///< key -> its replacement line
  std::string key;                                          ///< the key the RigError must name
  std::string why;                                          ///< a fragment of its message
  std::string text() const {
    std::string t = kHandWrittenRig;
    for (const auto& [k, line] : lines) t = withRigLine(t, k, line);
    return t;
  }
};

inline void PrintTo(const HostileRig& r, std::ostream* os) { *os << r.name; }

/// Rig numbers outside the physical bounds (rig_limits): each made load() build light planes or
/// accept a geometry without bound, or accepted nonsense.
inline std::vector<HostileRig> hostileRigs() {
  return {
      {"period_1e-9", {{"pattern_period", "pattern_period: 1e-9"}}, "pattern_period", "at least 1 projector pixel"},
      {"period_1e-3", {{"pattern_period", "pattern_period: 1e-3"}}, "pattern_period", "at least 1 projector pixel"},
      {"period_half_pixel", {{"pattern_period", "pattern_period: 0.5"}}, "pattern_period", "at least 1 projector pixel"},
      {"too_many_fringes",
       {{"projector_width", "projector_width: 65536"}, {"pattern_period", "pattern_period: 1.25"}},
       "pattern_period",
       "fringes"},
      {"projector_width_huge", {{"projector_width", "projector_width: 2147483647"}}, "projector_width", "at most 65536"},
      {"projector_height_huge", {{"projector_height", "projector_height: 2147483647"}}, "projector_height", "at most 65536"},
      {"image_width_huge", {{"image_width", "image_width: 2147483647"}}, "image_width", "at most 65536"},
      {"image_height_huge", {{"image_height", "image_height: 100000"}}, "image_height", "at most 65536"},
      {"image_pixels_huge",
       {{"image_width", "image_width: 65536"}, {"image_height", "image_height: 65536"}},
       "image_width",
       "pixels"},
      {"offset_huge", {{"pattern_offset", "pattern_offset: 1e300"}}, "pattern_offset", "within"},
      // Found by fuzz/fuzz_rig_file: OpenCV allocates rows x cols before it counts the data.
      {"matrix_claims_gigabytes",
       {{"M2", "M2: !!opencv-matrix\n   rows: 3\n   cols: 1000000000\n   dt: d\n"
               "   data: [ 800., 0., 319.5, 0., 800., 239.5, 0., 0., 1. ]"}},
       "M2",
       "rows x cols = 3 x 1000000000 does not match the 9 values"},
      {"matrix_cols_missing",
       {{"M2", "M2: !!opencv-matrix\n   rows: 3\n   dt: d\n   data: [ 800., 0., 319.5, 0., 800., 239.5, 0., 0., 1. ]"}},
       "M2",
       "integer rows and cols"},
      {"steps_huge",
       {{"pattern_type", "pattern_type: sinusoid"}, {"pattern_steps", "pattern_steps: 1000000"}},
       "pattern_steps",
       "3 to 64 steps"},
      {"reference_plane_far", {{"reference_plane", "reference_plane: [ 0., 0., -1., 1e30 ]"}}, "reference_plane",
       "from the camera"},
      {"reference_plane_behind", {{"reference_plane", "reference_plane: [ 0., 0., 1., 550. ]"}}, "reference_plane",
       "behind the cameras"},
      {"reference_plane_through_camera", {{"reference_plane", "reference_plane: [ 0., 0., -1., 0. ]"}},
       "reference_plane", "not in front of the cameras"},
  };
}

/// Rig texts whose structure the reader refuses before OpenCV parses them. OpenCV 4.6's YAML
/// parser loops forever on the first three (fuzz/fuzz_rig_file found the first; checked with a
/// bare cv::FileStorage): after the first top-level collection it skips three characters and
/// never moves past a '-' that does not begin "---". The last two it refuses itself ("Key may not
/// start with '-'"); the same rule refuses them here, naming the line. Then a compressed file.
struct HostileRigText {
  std::string name;  ///< file stem
  std::string text;
  std::string why;   ///< a fragment of the IoError's message
};

inline std::vector<HostileRigText> hostileRigTexts() {
  return {
      {"yaml_hang_found", "%YAML:1.\n----u\ni\ni", "line 2: \"---\" must stand alone"},
      {"yaml_hang_indented_sequence", "%YAML:1.0\n---\n   - u\ni\n-i\n", "line 3: the first key must start in column 0"},
      {"yaml_hang_after_end", "%YAML:1.0\n---\na: 1\n...\n-x\n", "line 5: nothing may follow"},
      {"yaml_dash_in_column_0", "%YAML:1.0\n---\na: 1\n-x\n", "line 4: a line in column 0 must start with a key, not '-'"},
      {"yaml_second_document", "%YAML:1.0\n---\na: 1\n---\nb: 2\n", "line 4: a second document"},
      // OpenCV's file mode would decompress it, past the structure check: refused, saying why.
      {"gzip_compressed", std::string("\x1f\x8b\x08\x00\x00\x00\x00\x00\x00\x03", 10), "gzip-compressed"},
  };
}

}  // namespace moire_pcl::test
