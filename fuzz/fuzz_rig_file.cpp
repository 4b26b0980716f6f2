// libFuzzer target: the rig file reader (StereoMoireRig::loadFromString, the checks load() runs
// on a file) on the input bytes. A rig it accepts must pass validate() again, and save() and
// load() must give it back with the same cameras and light planes.
//
// Only inputs in the line grammar of rig files (what OpenCV writes and what docs/rig-file.md
// shows: "%YAML:1.0", "---", "key: value", a matrix's indented rows/cols/dt/data, continued data
// lines) reach the reader; the others are rejected (-1). OpenCV 4.6's YAML lexer itself, fed raw
// bytes, fails within seconds in ways the reader cannot prevent: "%YAML:1.\n----u\ni\ni" loops
// forever inside FileStorage::open (fuzz/README.md). The target is the reader's checks.
#include "fuzz_common.h"

#include "moire_pcl/geometry/stereo_moire_rig.h"

#include <cctype>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <string>
#include <string_view>

using namespace moire_pcl;

namespace {

bool keyChar(char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '_'; }
bool scalarChar(char c) { return keyChar(c) || c == '.' || c == '+' || c == '-'; }

// A value: "!!opencv-matrix", a scalar, or (part of) a flow list of scalars, "[ 1., 2.," opening
// one that continues on the next lines and "3. ]" closing it. `open` is the list state.
bool valueOk(std::string_view v, bool& open, bool& matrix) {
  if (v == "!!opencv-matrix") {
    if (open) return false;
    matrix = true;
    return true;
  }
  std::size_t i = 0;
  auto spaces = [&] {
    while (i < v.size() && v[i] == ' ') ++i;
  };
  spaces();
  if (!open && i < v.size() && v[i] != '[') {  // a scalar
    while (i < v.size() && scalarChar(v[i])) ++i;
    return i > 0 && i == v.size();
  }
  if (!open) {
    if (i == v.size()) return false;
    open = true;
    ++i;
  }
  while (true) {  // scalars separated by commas, then "]" or the end of the line
    spaces();
    if (i == v.size()) return true;
    if (v[i] == ']') {
      open = false;
      return i + 1 == v.size();
    }
    const std::size_t s = i;
    while (i < v.size() && scalarChar(v[i])) ++i;
    if (i == s) return false;
    spaces();
    if (i < v.size() && v[i] == ',') ++i;
    else if (i < v.size() && v[i] != ']') return false;
  }
}

bool looksLikeARigFile(std::string_view t) {
  constexpr std::string_view head = "%YAML:1.0\n---\n";
  if (t.substr(0, head.size()) != head) return false;
  t.remove_prefix(head.size());
  bool open = false, matrix = false;
  while (!t.empty()) {
    const std::size_t n = t.find('\n');
    std::string_view line = t.substr(0, n);
    t.remove_prefix(n == std::string_view::npos ? t.size() : n + 1);
    std::size_t indent = 0;
    while (indent < line.size() && line[indent] == ' ') ++indent;
    line.remove_prefix(indent);
    if (open) {  // a list's next line
      if (indent < 4 || !valueOk(line, open, matrix)) return false;
      continue;
    }
    if (indent != 0 && !(indent == 3 && matrix)) return false;
    if (indent == 0) matrix = false;
    std::size_t k = 0;
    while (k < line.size() && keyChar(line[k])) ++k;
    if (k == 0 || line.substr(k, 2) != ": " || !valueOk(line.substr(k + 2), open, matrix)) return false;
  }
  return !open;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const fuzz::ScratchFile scratch(".yml");
  const std::string text(reinterpret_cast<const char*>(data), size);
  if (!looksLikeARigFile(text)) return -1;
  fuzz::expectOnlyLibraryErrors([&] {
    const StereoMoireRig rig = StereoMoireRig::loadFromString(text);
    rig.validate();  // throws nothing for a rig load() returned
    rig.save(scratch.path());
    const StereoMoireRig back = StereoMoireRig::load(scratch.path());
    fuzz::require(back.left().imageSize() == rig.left().imageSize(), "saved rig reads back with another image size");
    fuzz::require(back.left().K() == rig.left().K() && back.right().K() == rig.right().K(),
                  "saved rig reads back with other camera matrices");
    fuzz::require(back.R() == rig.R() && back.T() == rig.T(), "saved rig reads back with another pose");
    fuzz::require(back.hasProjector() == rig.hasProjector(), "saved rig reads back with(out) a projector");
    fuzz::require(back.lightPlanes().size() == rig.lightPlanes().size(),
                  "saved rig reads back with another number of light planes");
    fuzz::require(back.referencePlane().has_value() == rig.referencePlane().has_value(),
                  "saved rig reads back with(out) a reference plane");
    if (fuzz::verbose()) std::fprintf(stderr, "fuzz: read a rig with %zu light planes\n", rig.lightPlanes().size());
  });
  return 0;
}
