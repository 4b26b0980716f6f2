// libFuzzer target: the rig file reader (StereoMoireRig::loadFromString, the checks load() runs
// on a file) on the input bytes. A rig it accepts must pass validate() again, and save() and
// load() must give it back with the same cameras and light planes.
//
// Every input reaches the reader. OpenCV 4.6's YAML parser loops forever on some texts (the first
// found here: "%YAML:1.\n----u\ni\ni"); the reader checks a YAML text's structure before OpenCV
// sees it (docs/rig-file.md, "Structure"), so such an input is an IoError, and a hang is a finding.
#include "fuzz_common.h"

#include "moire_pcl/geometry/stereo_moire_rig.h"

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <string>

using namespace moire_pcl;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const fuzz::ScratchFile scratch(".yml");
  const std::string text(reinterpret_cast<const char*>(data), size);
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
