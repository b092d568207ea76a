// The format registry: one entry per reader, in detection order (most specific first).
#include "ingest/source.h"

namespace d3p::ingest::internal {

// Each reader file defines its Format factory; they are listed here.

const std::vector<Format>& Formats() {
  static const std::vector<Format> formats = {
  };
  return formats;
}

}  // namespace d3p::ingest::internal
