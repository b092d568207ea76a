// The format registry: one entry per reader, in detection order (most specific first).
#include "ingest/source.h"

namespace d3p::ingest::internal {

// Each reader file defines its Format factory; they are listed here.
Format McapFormat();     // recording_source.cc
Format Rosbag2Format();  // recording_source.cc
Format Rosbag1Format();  // recording_source.cc
Format D3pHdf5Format();   // sim/d3p_hdf5.cc
Format AlohaFormat();     // sim/aloha.cc
Format RobomimicFormat(); // sim/robomimic.cc
Format ZarrFormat();      // sim/zarr.cc
Format RlbenchFormat();   // sim/rlbench.cc
Format LeRobotFormat();   // sim/lerobot.cc (through d3p::interop)

const std::vector<Format>& Formats() {
  static const std::vector<Format> formats = {
      McapFormat(), Rosbag1Format(), Rosbag2Format(),
      D3pHdf5Format(),
      AlohaFormat(),
      RobomimicFormat(),
      ZarrFormat(),
      LeRobotFormat(),
      RlbenchFormat(),
  };
  return formats;
}

}  // namespace d3p::ingest::internal
