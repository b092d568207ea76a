// Internal: the per-recording conversion of `d3p ingest` (recording_source.cc) over a recording
// the caller opens. `d3p record` spools each live episode to an MCAP file and converts it here,
// so a recorded episode equals `d3p ingest` of the same messages by construction.
#pragma once

#include <functional>
#include <memory>
#include <string>

#include "ingest/ingest.h"
#include "ingest/recording.h"
#include "ingest/source.h"

namespace d3p::ingest::internal {

// A Source with one episode: the recording `open` returns (called once per pass over the
// messages, so it must reopen the same bytes each time). `path` names it in errors and gives the
// episode label (its file name). Throws std::invalid_argument for a bad mapping, like ingest.
std::unique_ptr<Source> OpenRecordingSource(const std::string& path,
                                            std::function<std::unique_ptr<Recording>()> open,
                                            const IngestOptions& options);

}  // namespace d3p::ingest::internal
