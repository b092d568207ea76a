// d3p::base: the plumbing every module needs and none owns. Files are replaced atomically
// (PATH.partial, fsync, rename, fsync of the folder: a crash leaves the old PATH or the new one,
// never a torn one), inputs are checked to be regular files and outputs to be none of the
// inputs (SameFile, by identity), whole files are read (ReadFile), numbers are formatted
// (FormatG, FormatFixed), RGB8 images are encoded as PNG, curves are rasterised into PNG
// plots with axis labels, tick values and a legend (a built-in 5x7 bitmap font), and benchmarks
// take medians of wall times from a steady clock; success counts get Wilson intervals;
// Version() is the binary's version.
// Input and output: paths, byte strings, RGB8 pixels [H, W, 3] row-major, doubles.
// Depends on the standard library and zlib only; no other d3p module, no HDF5, torch or OpenCV.
#pragma once

#include <array>
#include <chrono>
#include <cstdint>
#include <functional>
#include <limits>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace d3p::base {

// ---- atomic files ----

// Replaces PATH with what `write` puts at PATH.partial (a file or a folder, written by any
// means: a torch archive, an HDF5 file, a folder of files). A stale PATH.partial is removed
// first. After `write` returns, the partial is fsynced (a folder: every file in it, then every
// folder in it), renamed over PATH (an existing folder PATH is swapped out atomically and then
// removed), and PATH's parent folder is fsynced. If `write` or any step throws, the partial is
// removed and the exception rethrown; PATH is then untouched. I/O failures throw
// std::runtime_error naming the path and the errno text.
void ReplaceAtomic(const std::string& path,
                   const std::function<void(const std::string& partial_path)>& write);
// The second half of ReplaceAtomic, for writers that stream into PATH.partial over their
// lifetime (the dataset Writer, the MCAP writer): fsyncs PATH.partial, renames it over PATH,
// fsyncs the parent. On failure removes PATH.partial and throws std::runtime_error as above.
void CommitPartial(const std::string& path);
// ReplaceAtomic with a file holding exactly `bytes`.
void WriteFileAtomic(const std::string& path, std::string_view bytes);

// ---- file identity and kind ----

// True when `a` and `b` name the same file: both exist and have the same device and inode
// (hard links, symlinks, "./x" vs "x", "../d/x" all count), or one does not exist yet and
// resolves to where the other is (realpath of its parent folder + its name, compared with the
// other's realpath; two missing paths compare that way too). False for an empty path. Use it
// to refuse an output that is also an input before anything is written.
bool SameFile(const std::string& a, const std::string& b);
// Throws std::runtime_error "PATH: no such file" when `path` does not exist (or a folder on
// the way is not one), "PATH: not a regular file (a FIFO)" (likewise "a directory", "a
// character device", "a block device", "a socket") when it is not a regular file (symlinks are
// followed), "PATH: cannot open: <errno text>" when it cannot be stat'ed. Call it before
// opening an input for reading: opening a FIFO or a device would block or read forever.
void RequireRegularFile(const std::string& path);
// The bytes of the regular file at `path`, read whole (text or binary alike, no translation).
// Throws std::runtime_error as RequireRegularFile does when it is missing or not a regular
// file, "PATH: cannot read: <errno text>" when it cannot be opened, "PATH: read error" when a
// read fails.
std::string ReadFile(const std::string& path);
// Sets SIGXFSZ to ignored in this process (idempotent), so that a write past the file-size
// limit (`ulimit -f`) fails with EFBIG, which the writer reports as an error and cleans up
// after (PATH.partial removed), instead of the kernel killing the process with the partial left
// behind. ReplaceAtomic and the dataset writer call it before writing; a main may call it first.
void IgnoreFileSizeSignal();

// ---- PNG ----

// PNG bytes of an RGB8 image: `rgb` is [height, width, 3] row-major. 8-bit RGB, no interlace,
// filter 0 on every row, one zlib (level 6) IDAT chunk: the same pixels give the same bytes.
// Throws std::invalid_argument when width or height is < 1.
std::vector<uint8_t> EncodePng(const uint8_t* rgb, int width, int height);
// EncodePng written to `path` with WriteFileAtomic. Throws as both do.
void WritePng(const std::string& path, const uint8_t* rgb, int width, int height);

// An RGB8 image: pixels [height, width, 3] row-major.
struct RgbImage {
  int width = 0;
  int height = 0;
  std::vector<uint8_t> pixels;
};
// WritePng of `image`; throws std::invalid_argument when pixels is not width * height * 3.
void WritePng(const std::string& path, const RgbImage& image);

// ---- plots ----

using Rgb = std::array<uint8_t, 3>;
// Colours of the usual palette, in order: blue, orange, green, red, purple, brown.
inline constexpr Rgb kPalette[6] = {{31, 119, 180}, {255, 127, 14},  {44, 160, 44},
                                    {214, 39, 40},  {148, 103, 189}, {140, 86, 75}};

// One curve of a panel: points (xs[i], ys[i]) joined by lines `line_px` thick (0: no line) and
// drawn as filled dots of radius `dot_px` (0: no dots). Non-finite points, and points with
// y <= 0 on a log axis, are skipped (a line does not bridge them). A non-empty `name` gets a
// legend entry; series with the same name and colour share one entry.
struct Series {
  std::string name;
  std::vector<double> xs, ys;  // same length
  Rgb rgb{0, 0, 0};
  int line_px = 1;
  int dot_px = 0;
};

// One panel: a frame, `title` above it, tick values and labels on both axes, the legend in the
// top right corner. Ranges: x_min/x_max and y_min/y_max where set (finite), else from the data
// (y with 5% headroom on a linear axis; a log axis spans whole decades and ticks each one).
// `x_marks`: short ticks inside the top edge at these x (e.g. query instants).
struct Axes {
  std::string title, x_label, y_label;
  bool log_y = false;
  std::vector<Series> series;
  std::vector<double> x_marks;
  double x_min = std::numeric_limits<double>::quiet_NaN();
  double x_max = std::numeric_limits<double>::quiet_NaN();
  double y_min = std::numeric_limits<double>::quiet_NaN();
  double y_max = std::numeric_limits<double>::quiet_NaN();
};

// Panels laid out row by row, `columns` per row, each panel_width x panel_height pixels, white
// background. Text is the 5x7 font scaled by `text_scale`.
struct PlotLayout {
  int columns = 1;
  int panel_width = 800;
  int panel_height = 450;
  int text_scale = 1;
};

// The figure. Deterministic: the same panels give the same pixels. Throws std::invalid_argument
// when there are no panels, a series' xs and ys differ in length, or the layout is < 1 or too
// small to hold a plot area.
RgbImage RenderPlot(const std::vector<Axes>& panels, const PlotLayout& layout = {});

// Draws `text` (ASCII; other bytes show as '?') with its top-left corner at (x, y), each glyph
// 5x7 pixels plus 1 of spacing, times `scale`; `vertical`: rotated a quarter turn
// counter-clockwise, reading upwards from (x, y) being the bottom-left corner. Clipped to the
// image.
void DrawText(RgbImage* image, int x, int y, std::string_view text, Rgb rgb, int scale = 1,
              bool vertical = false);
// Width in pixels of `text` drawn at `scale` (6 * scale per glyph, less the last spacing).
int TextWidth(std::string_view text, int scale = 1);
// Fills the pixels x0 <= x < x1, y0 <= y < y1 with `rgb`, clipped to the image (for charts
// drawn beside RenderPlot's: the study report's bars and whiskers).
void FillRect(RgbImage* image, int x0, int y0, int x1, int y1, Rgb rgb);

// ---- enum names ----

// One row of an enum's name table, for its Name() and Parse...() (model::Branches,
// export_::Aggregation, ...): `static constexpr EnumName<E> kTable[] = {{E::kA, "a"}, ...};`.
template <typename E>
struct EnumName {
  E value;
  const char* name;
};
// The name of `v` in `table` ("?" when it is missing).
template <typename E, size_t N>
const char* NameOf(E v, const EnumName<E> (&table)[N]) {
  for (const auto& row : table)
    if (row.value == v) return row.name;
  return "?";
}
// The value named `name`. Throws std::invalid_argument "WHAT: 'NAME' is not one of a|b|c".
template <typename E, size_t N>
E ParseName(const std::string& name, const char* what, const EnumName<E> (&table)[N]) {
  std::string list;
  for (const auto& row : table) {
    if (name == row.name) return row.value;
    list += std::string(list.empty() ? "" : "|") + row.name;
  }
  throw std::invalid_argument(std::string(what) + ": '" + name + "' is not one of " + list);
}

// ---- text ----

// "a,b,,c" -> {"a", "b", "c"}: the comma-separated items of `s`, empty items dropped (flag
// values such as --joint-names and the foreign formats' --joints keys).
std::vector<std::string> SplitList(const std::string& s);

// FNV-1a, 64 bit, of `size` bytes at `data`, continuing from `h` (FNV's offset basis when
// omitted): the dataset fingerprint, the journal's checksums, the study's config hash.
inline constexpr uint64_t kFnv1aBasis = 14695981039346656037ull;
// The basis the journal and the study's run hash started from (FNV's basis with its last digit
// dropped), kept so that existing journals and study run folders keep their names and sums.
inline constexpr uint64_t kFnv1aLegacyBasis = 1469598103934665603ull;
uint64_t Fnv1a64(const void* data, size_t size, uint64_t h = kFnv1aBasis);

// ---- number formatting ----

// `v` as printf's "%.*g" writes it with `digits` significant digits, which is what
// `std::ostream << v` prints at precision `digits` (6, the default): "-1", "1e-05", "0.333333".
std::string FormatG(double v, int digits = 6);
// `v` as printf's "%.*f" writes it, `digits` decimals: FormatFixed(0.5, 2) is "0.50".
std::string FormatFixed(double v, int digits);

// ---- timing ----

// The median of `values` (the mean of the two middle ones for an even count). Throws
// std::invalid_argument when `values` is empty.
double Median(std::vector<double> values);

// ---- statistics ----

// The two-sided 95% normal quantile, scipy.stats.norm.ppf(0.975).
inline constexpr double kZ95 = 1.959963984540054;
// The Wilson score interval of k successes out of n at quantile z: {low, high} in [0, 1], equal
// to scipy's binomtest(k, n).proportion_ci(method="wilson"). n = 0 gives {0, 1} (nothing is
// known; scipy refuses n = 0). Throws std::invalid_argument unless 0 <= k <= n.
std::pair<double, double> Wilson(int k, int n, double z = kZ95);

// Wall time on the steady clock since construction or the last Restart(), in seconds.
class Stopwatch {
 public:
  Stopwatch() : start_(std::chrono::steady_clock::now()) {}
  void Restart() { start_ = std::chrono::steady_clock::now(); }
  double Seconds() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  }

 private:
  std::chrono::steady_clock::time_point start_;
};

// ---- version ----

// "d3p X.Y.Z" (the project version CMake compiled in; "d3p unknown" without one). Never throws.
std::string Version();

}  // namespace d3p::base
