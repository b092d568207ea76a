// d3p::study internals shared by the module's files: an flock held by RAII, number formatting, the
// study-file comparison, the checked cell.json.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

namespace d3p::study::internal {

// An exclusive flock on PATH (created), released by the destructor.
class FileLock {
 public:
  FileLock(const std::string& path, bool wait);
  ~FileLock();
  FileLock(const FileLock&) = delete;
  FileLock& operator=(const FileLock&) = delete;
  bool held() const { return held_; }

 private:
  int fd_ = -1;
  bool held_ = false;
};

// base::FormatFixed with one decimal unless told.
std::string Fmt(double v, int digits = 1);

// Whether two study file texts are the same study whatever their comments and layout
// (compared as parsed YAML): an edited comment (a corrected time estimate) must not strand a
// half-run study.
bool SameStudy(const std::string& a, const std::string& b);

// A finished cell's record DIR/cells/<id>/cell.json, parsed and checked to hold what the
// report and the plan read (eval.<mode>.{successes, episodes, seeds, success}, train.seconds,
// mean_query_ms). Throws std::runtime_error "PATH: ..." (one line, no parser jargon) for a
// non-regular file, text that is not JSON, or a record missing or mistyping one of those.
nlohmann::json ReadCellJson(const std::string& path);

}  // namespace d3p::study::internal
