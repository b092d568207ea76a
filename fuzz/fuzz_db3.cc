// libFuzzer target: the rosbag2 .db3 reader on arbitrary sqlite3 database images (schema
// detection, topics, messages, summaries).
#include <cstddef>
#include <cstdint>
#include <stdexcept>

#include "ingest/recording.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace d3p::ingest::internal;
  try {
    auto rec = OpenDb3Memory(data, size);
    uint64_t sum = 0;
    rec->Read([](int) { return true; }, [&](const MessageView& m) {
      for (size_t i = 0; i < m.size; ++i) sum += m.data[i];
    });
    rec->Summarize();
    (void)sum;
  } catch (const std::exception&) {
  }
  return 0;
}
