// Internal: what the foreign-format readers (RLBench, robomimic, ALOHA, D3P HDF5, zarr, LeRobot)
// share: image decode and resize, the action conventions, timestamps, natural-order file
// listing, the two HDF5 reads on top of dataset/hdf5.h (natural-order group members, camera
// datasets), and the ForeignFormat entries they register in foreign_formats.cc.
#pragma once

#include <atomic>
#include <cstdint>
#include <string>
#include <vector>

#include "base/base.h"
#include "interop/foreign.h"

namespace d3p::dataset::hdf5 {
class File;  // dataset/hdf5.h, included by the HDF5 readers' .cc files
}

namespace d3p::interop::internal {

// Registry entries (one per reader file), listed in foreign_formats.cc.
ForeignFormat D3pHdf5Format();    // d3p_hdf5.cc
ForeignFormat AlohaFormat();      // aloha.cc
ForeignFormat RobomimicFormat();  // robomimic.cc
ForeignFormat ZarrFormat();       // zarr.cc
ForeignFormat LeRobotFormat();    // lerobot_source.cc
ForeignFormat RlbenchFormat();    // rlbench.cc

// A decoded image, row-major [h, w, 3] RGB.
struct Image {
  int height = 0;
  int width = 0;
  std::vector<uint8_t> rgb;
};

// Reads a PNG/JPEG file as RGB. Throws std::runtime_error naming the file.
Image ReadColorFile(const std::string& path);
// Decodes JPEG/PNG bytes keeping the channel order the encoder was given (ALOHA's recorder
// hands RGB arrays to cv2.imencode, so this returns RGB). Throws naming `where`.
Image DecodeImageBytes(const uint8_t* data, size_t size, const std::string& where);
// Reads an RLBench depth PNG (24-bit: value = 65536 R + 256 G + B, R the high byte) and
// returns metres = near + value / (2^24 - 1) * (far - near), [h, w]. Throws naming the file.
std::vector<float> ReadDepthPng(const std::string& path, double near_m, double far_m, int* height,
                                int* width);

// The output side of a height x width source under `o` (OutputSide of interop/image.h: 0 keeps
// the source size, which a source no larger than o.image_size does unless o.upscale).
int OutputSide(const ForeignOptions& o, int height, int width);
// Appends one RGB frame to `cam`, resized to OutputSide(o, height, width) square:
// cv::INTER_AREA when shrinking both sides, cv::INTER_LINEAR otherwise. The first frame sets
// the camera's size; `where` names the frame in errors. Returns true when it upscaled.
bool AppendFrame(const uint8_t* rgb, int height, int width, const ForeignOptions& o,
                 dataset::CameraFrames* cam, const std::string& where);
// Appends one depth frame (metres, [h, w]) resized (as AppendFrame) with cv::INTER_NEAREST and
// stored as 24-bit micrometres in the three channels, R the high byte: metres = (65536 R + 256 G
// + B) * 1e-6. Values outside [0, 16.777215] m are clamped and counted in *clamped.
void AppendDepth(const std::vector<float>& metres, int height, int width, const ForeignOptions& o,
                 dataset::CameraFrames* cam, int64_t* clamped);
// The issue that says camera `camera` of `input` was upscaled from height x width (0 x 0:
// not said) to side (an explicit --image-size asked for it), added to `issues` once per source:
// `noted` is the source's flag.
void NoteUpscale(const std::string& input, const std::string& camera, int height, int width,
                 int side, std::atomic<bool>* noted, std::vector<ForeignIssue>* issues);

// Fills e->action from e->qpos (observed / next) or from `command` ([T, command_dim], the
// file's own actions). Throws std::runtime_error naming `where` when command is needed but
// empty.
void FillActions(ForeignAction source, const std::vector<float>& command, int command_dim,
                 dataset::Episode* e, const std::string& where);
// t * 1e9 / fps, rounded, for t in [0, n).
std::vector<int64_t> Timestamps(int64_t n, double fps);

// The comma-separated --joints keys: base::SplitList.
using base::SplitList;
// Natural order: "episode2" < "episode10".
bool NaturalLess(const std::string& a, const std::string& b);
// Names of entries of `dir` (files or folders), natural order.
std::vector<std::string> ListDir(const std::string& dir, bool folders);
// The *.hdf5 / *.h5 files directly inside `dir`, full paths, natural order.
std::vector<std::string> ListHdf5Files(const std::string& dir);
// True when `path` starts with the HDF5 signature (at 0, 512, 1024, ... as HDF5 allows).
bool LooksLikeHdf5(const std::string& path);

// The members of HDF5 group `group` in natural order (demo_2 before demo_10). Throws as
// dataset::hdf5::Children.
std::vector<std::string> Members(const dataset::hdf5::File& f, const std::string& group);
// Appends the first `frames` images of camera dataset `dataset` to `cam` (resized as
// AppendFrame does). Layouts: uint8 [T, H, W, 3] RGB, or uint8 [T, L] holding one JPEG/PNG per
// row zero-padded to L (ACT++ / mobile-ALOHA `compress`; decoded as their loader does, the
// padding ignored by the decoder). Reads blocks of rows of at most ~64 MB under the HDF5 lock
// and decodes them outside it. Throws std::runtime_error "FILE: DATASET[: ROW]: problem".
// Returns true when it upscaled a frame.
bool AppendCamera(const dataset::hdf5::File& f, const std::string& dataset, int64_t frames,
                  const ForeignOptions& o, dataset::CameraFrames* cam);

}  // namespace d3p::interop::internal
