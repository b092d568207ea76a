// d3p dataset -> LeRobot v3.0 folder (interop.h ConvertToLeRobot). The data files and each
// camera's MP4s are independent streams, each rolling over to the next file at its size
// threshold after an episode; they run on `jobs` threads. The meta/ files are written last from
// what the streams recorded per episode. Everything goes to OUT.partial/ (base::ReplaceAtomic).
#include <sys/stat.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <exception>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <thread>
#include <tuple>

#include "base/base.h"
#include "interop/interop.h"
#include "interop/lerobot_util.h"
#include "interop/parquet.h"
#include "interop/video.h"

namespace d3p::interop {
namespace {

namespace fs = std::filesystem;
using ojson = nlohmann::ordered_json;
using internal::FormatTemplate;

constexpr int64_t kMiB = 1024 * 1024;

// Where one episode went in one stream (the data files or one camera's MP4s).
struct Placement {
  int64_t chunk = 0, file = 0;
  double from_s = 0, to_s = 0;  // videos: the episode's span inside its MP4
};

// File number k of a stream -> (chunk, file) with `per_chunk` files per chunk folder.
std::pair<int64_t, int64_t> ChunkFile(int64_t k, int64_t per_chunk) {
  return {k / per_chunk, k % per_chunk};
}

std::string Path(const std::string& root, const std::string& tmpl, int64_t chunk, int64_t file,
                 const std::string& video_key = "") {
  std::map<std::string, std::string> v = {{"chunk_index", std::to_string(chunk)},
                                          {"file_index", std::to_string(file)}};
  if (!video_key.empty()) v["video_key"] = video_key;
  const std::string p = root + "/" + FormatTemplate(tmpl, v);
  fs::create_directories(fs::path(p).parent_path());
  return p;
}

// The task string a d3p episode source carries (" [task: T]" as LeRobotReader writes it).
std::string TaskOf(const std::string& source) {
  const std::string tag = " [task: ";
  const size_t at = source.rfind(tag);
  if (at == std::string::npos || source.back() != ']') return "";
  return source.substr(at + tag.size(), source.size() - at - tag.size() - 1);
}

parquet::Column IntColumn(const std::string& name, std::vector<int64_t> v) {
  parquet::Column c;
  c.info = {name, parquet::Type::kInt64, false, false};
  c.rows = static_cast<int64_t>(v.size());
  c.i64 = std::move(v);
  return c;
}
parquet::Column DoubleColumn(const std::string& name, parquet::Type type, std::vector<double> v) {
  parquet::Column c;
  c.info = {name, type, false, false};
  c.rows = static_cast<int64_t>(v.size());
  c.f64 = std::move(v);
  return c;
}
// A list column of `rows` rows of `dim` values each.
parquet::Column ListColumn(const std::string& name, parquet::Type type, const float* x,
                           int64_t rows, int dim) {
  parquet::Column c;
  c.info = {name, type, true, false};
  c.rows = rows;
  c.f64.assign(x, x + rows * dim);
  c.offsets.resize(rows + 1);
  for (int64_t i = 0; i <= rows; ++i) c.offsets[i] = i * dim;
  return c;
}
parquet::Column DoubleListColumn(const std::string& name,
                                 const std::vector<std::vector<double>>& rows) {
  parquet::Column c;
  c.info = {name, parquet::Type::kDouble, true, false};
  c.rows = static_cast<int64_t>(rows.size());
  c.offsets.push_back(0);
  for (const auto& r : rows) {
    c.f64.insert(c.f64.end(), r.begin(), r.end());
    c.offsets.push_back(static_cast<int64_t>(c.f64.size()));
  }
  return c;
}

std::vector<parquet::ColumnInfo> Infos(const std::vector<parquet::Column>& cols) {
  std::vector<parquet::ColumnInfo> v;
  for (const auto& c : cols) v.push_back(c.info);
  return v;
}

void WriteParquet(const std::string& path, const std::vector<parquet::Column>& cols,
                  const parquet::WriterOptions& o = {}) {
  std::unique_ptr<parquet::Writer> w = parquet::Writer::Create(path, Infos(cols), o);
  w->Append(cols);
  w->Close();
}

// An integral value as a JSON integer (LeRobot writes fps 10, not 10.0), else the double.
ojson IntegralJson(double fps) {
  if (std::abs(fps - std::round(fps)) < 1e-9) return static_cast<int64_t>(std::llround(fps));
  return fps;
}

int64_t TreeBytes(const std::string& dir) {
  int64_t n = 0;
  std::error_code ec;
  for (const auto& e : fs::recursive_directory_iterator(dir, ec))
    if (e.is_regular_file(ec)) n += static_cast<int64_t>(e.file_size(ec));
  return n;
}

// Runs `tasks` on `jobs` threads; rethrows the first exception after all have stopped.
void RunParallel(const std::vector<std::function<void()>>& tasks, int jobs) {
  std::atomic<size_t> next{0};
  std::atomic<bool> failed{false};
  std::exception_ptr error;
  std::mutex mu;
  auto worker = [&] {
    for (;;) {
      const size_t i = next++;
      if (i >= tasks.size() || failed) return;
      try {
        tasks[i]();
      } catch (...) {
        std::lock_guard<std::mutex> lock(mu);
        if (!error) error = std::current_exception();
        failed = true;
      }
    }
  };
  std::vector<std::thread> pool;
  const int n = std::max(1, std::min<int>(jobs, static_cast<int>(tasks.size())));
  for (int k = 1; k < n; ++k) pool.emplace_back(worker);
  worker();
  for (auto& t : pool) t.join();
  if (error) std::rethrow_exception(error);
}

}  // namespace

LeRobotWriteReport ConvertToLeRobot(const std::string& d3p_file, const std::string& out_dir_in,
                                    const LeRobotWriteOptions& o,
                                    const dataset::ProgressFn& progress) {
  base::Stopwatch clock;
  std::string out_dir = out_dir_in;
  while (out_dir.size() > 1 && out_dir.back() == '/') out_dir.pop_back();
  if (out_dir.empty()) throw std::invalid_argument("convert: no output folder given (-o)");
  if (o.codec != "av1" && o.codec != "h264" && o.codec != "hevc")
    throw std::invalid_argument("convert: --codec '" + o.codec + "' is not one of av1|h264|hevc");
  if (o.crf < 0 || o.crf > 63) throw std::invalid_argument("convert: --crf must be in 0..63");
  if (o.gop < 1) throw std::invalid_argument("convert: --gop must be >= 1");
  if (o.jobs < 1) throw std::invalid_argument("convert: --jobs must be >= 1");
  if (!(o.data_files_size_in_mb > 0) || !(o.video_files_size_in_mb > 0) || o.chunks_size < 1)
    throw std::invalid_argument("convert: file size thresholds must be > 0 and chunks_size >= 1");
  if (o.stats_frames < 1) throw std::invalid_argument("convert: stats_frames must be >= 1");
  base::RequireRegularFile(d3p_file);
  if (base::SameFile(d3p_file, out_dir))
    throw std::invalid_argument(out_dir + ": output is also the input (" + d3p_file + ")");
  {
    struct stat st;
    if (::lstat(out_dir.c_str(), &st) == 0) {
      if (!S_ISDIR(st.st_mode))
        throw std::invalid_argument(out_dir + ": exists and is not a folder");
      const bool empty = fs::is_empty(out_dir);
      if (!empty && !o.overwrite)
        throw std::invalid_argument(out_dir +
                                    ": exists and is not empty (use --overwrite to replace it)");
      // the input must not live inside the folder that gets replaced
      const std::string in = fs::weakly_canonical(d3p_file).string(),
                        od = fs::weakly_canonical(out_dir).string();
      if (in.rfind(od + "/", 0) == 0)
        throw std::invalid_argument(out_dir + ": the input " + d3p_file + " is inside it");
    }
  }
  dataset::Reader reader(d3p_file);
  const dataset::DatasetInfo& info = reader.info();
  if (info.episodes.empty() || info.num_frames == 0)
    throw std::invalid_argument(d3p_file + ": has no episodes to convert");
  for (const dataset::CameraInfo& c : info.cameras) {
    if (c.width % 2 || c.height % 2)
      throw std::invalid_argument(d3p_file + ": camera " + c.name + " is " +
                                  std::to_string(c.width) + "x" + std::to_string(c.height) +
                                  "; yuv420p video needs even sides");
    if (o.codec == "av1" && (c.width < 64 || c.height < 64))
      throw std::invalid_argument(d3p_file + ": camera " + c.name + " is " +
                                  std::to_string(c.width) + "x" + std::to_string(c.height) +
                                  "; SVT-AV1 needs at least 64 px a side (use --codec h264)");
  }
  const int64_t E = static_cast<int64_t>(info.episodes.size()), N = info.num_frames;
  const int Dq = info.qpos_dim, Da = info.action_dim;
  const double fps = info.fps;
  const size_t C = info.cameras.size();

  // tasks: first appearance order
  std::string default_task = o.task;
  if (default_task.empty()) default_task = fs::path(d3p_file).stem().string();
  std::vector<std::string> tasks;
  std::vector<int64_t> task_of(E);
  for (int64_t e = 0; e < E; ++e) {
    std::string t = TaskOf(info.episodes[e].source);
    if (t.empty()) t = default_task;
    auto it = std::find(tasks.begin(), tasks.end(), t);
    if (it == tasks.end()) it = tasks.insert(tasks.end(), t);
    task_of[e] = it - tasks.begin();
  }
  bool all_success_known = true;
  for (const auto& ep : info.episodes) all_success_known &= ep.success >= 0;

  std::vector<std::string> keys;
  for (const auto& c : info.cameras) keys.push_back(internal::kCameraPrefix + c.name);
  std::vector<Placement> data_place(E);
  std::vector<std::vector<Placement>> video_place(C, std::vector<Placement>(E));
  std::vector<internal::ChannelHistograms> hist(C);
  std::vector<double> sq_err(C, 0), sq_count(C, 0);
  int64_t data_files = 0;
  std::vector<int64_t> video_files(C, 0);
  // sampled frames for image stats: evenly spaced global indices
  const int64_t samples = std::min<int64_t>(o.stats_frames, N);
  std::vector<uint8_t> sampled(N, 0);
  for (int64_t k = 0; k < samples; ++k) sampled[samples == 1 ? 0 : k * (N - 1) / (samples - 1)] = 1;

  std::mutex progress_mu;
  std::atomic<int64_t> encoded{0};
  const int64_t total_camera_frames = N * static_cast<int64_t>(C);
  auto report_progress = [&](int64_t add) {
    const int64_t done = encoded += add;
    if (!progress) return;
    std::lock_guard<std::mutex> lock(progress_mu);
    progress(done, total_camera_frames);
  };

  auto check_stop = [&] {
    if (o.stop && o.stop->load()) throw ConvertStopped(out_dir + ": stopped before it was written");
  };
  base::ReplaceAtomic(out_dir, [&](const std::string& root) {
    fs::create_directories(root + "/meta");
    std::vector<std::function<void()>> work;
    // the data files
    work.push_back([&] {
      const std::vector<float>& q = reader.qpos();
      const std::vector<float>& a = reader.action();
      std::unique_ptr<parquet::Writer> w;
      int64_t k = 0;
      for (int64_t e = 0; e < E; ++e) {
        check_stop();
        const dataset::EpisodeInfo& ep = info.episodes[e];
        const int64_t T = ep.length, s = ep.start;
        std::vector<parquet::Column> cols;
        std::vector<double> ts(T);
        std::vector<int64_t> fi(T), ei(T, e), gi(T), ti(T, task_of[e]);
        for (int64_t t = 0; t < T; ++t) {
          ts[t] = static_cast<double>(static_cast<float>(static_cast<double>(t) / fps));
          fi[t] = t;
          gi[t] = s + t;
        }
        cols.push_back(DoubleColumn("timestamp", parquet::Type::kFloat, std::move(ts)));
        cols.push_back(IntColumn("frame_index", std::move(fi)));
        cols.push_back(IntColumn("episode_index", std::move(ei)));
        cols.push_back(IntColumn("index", std::move(gi)));
        cols.push_back(IntColumn("task_index", std::move(ti)));
        cols.push_back(
            ListColumn("observation.state", parquet::Type::kFloat, q.data() + s * Dq, T, Dq));
        cols.push_back(ListColumn("action", parquet::Type::kFloat, a.data() + s * Da, T, Da));
        if (all_success_known) {
          parquet::Column c;
          c.info = {"next.success", parquet::Type::kBool, false, false};
          c.rows = T;
          c.i64.assign(T, 0);
          if (ep.success == 1) c.i64[T - 1] = 1;
          cols.push_back(std::move(c));
        }
        if (!w) {
          auto [chunk, file] = ChunkFile(k, o.chunks_size);
          w = parquet::Writer::Create(Path(root, internal::kV3DataPath, chunk, file), Infos(cols));
        }
        w->Append(cols);
        auto [chunk, file] = ChunkFile(k, o.chunks_size);
        data_place[e] = {chunk, file, 0, 0};
        if (static_cast<double>(w->BytesWritten()) >= o.data_files_size_in_mb * kMiB && e + 1 < E) {
          w->Close();
          w.reset();
          ++k;
        }
      }
      w->Close();
      data_files = k + 1;
    });
    // one stream per camera
    for (size_t c = 0; c < C; ++c)
      work.push_back([&, c] {
        const dataset::CameraInfo& cam = info.cameras[c];
        video::EncodeOptions eo;
        eo.codec = o.codec;
        eo.crf = o.crf;
        eo.gop = o.gop;
        eo.threads = 1;
        std::unique_ptr<video::Writer> w;
        std::string path;
        int64_t k = 0, first_global = 0;
        std::vector<uint8_t> img;
        auto check_psnr = [&](int64_t first, int64_t count) {
          if (!o.psnr) return;
          std::unique_ptr<video::Reader> r = video::Reader::Open(path);
          std::vector<uint8_t> dec(static_cast<size_t>(cam.height) * cam.width * 3);
          for (int64_t f = 0; f < count; ++f) {
            r->ReadFrame(f, dec.data());
            reader.ReadImage(static_cast<int>(c), first + f, &img);
            double se = 0;
            for (size_t b = 0; b < dec.size(); ++b) {
              const double d = double(dec[b]) - double(img[b]);
              se += d * d;
            }
            sq_err[c] += se;
            sq_count[c] += static_cast<double>(dec.size());
          }
        };
        for (int64_t e = 0; e < E; ++e) {
          const dataset::EpisodeInfo& ep = info.episodes[e];
          if (!w) {
            auto [chunk, file] = ChunkFile(k, o.chunks_size);
            path = Path(root, internal::kV3VideoPath, chunk, file, keys[c]);
            w = video::Writer::Create(path, cam.width, cam.height, fps, eo);
            first_global = ep.start;
          }
          Placement p;
          std::tie(p.chunk, p.file) = ChunkFile(k, o.chunks_size);
          p.from_s = static_cast<double>(w->frames()) / fps;
          for (int64_t t = 0; t < ep.length; ++t) {
            check_stop();
            const int64_t g = ep.start + t;
            reader.ReadImage(static_cast<int>(c), g, &img);
            w->Write(img.data());
            if (sampled[g])
              for (size_t b = 0; b < img.size(); b += 3)
                for (int ch = 0; ch < 3; ++ch) ++hist[c][ch][img[b + ch]];
          }
          p.to_s = static_cast<double>(w->frames()) / fps;
          video_place[c][e] = p;
          report_progress(ep.length);
          if (e + 1 == E ||
              static_cast<double>(w->BytesWritten()) >= o.video_files_size_in_mb * kMiB) {
            const int64_t count = w->frames();
            w->Close();
            w.reset();
            check_psnr(first_global, count);
            ++k;
          }
        }
        video_files[c] = k;
      });
    RunParallel(work, o.jobs);
    check_stop();

    // meta/episodes
    {
      std::vector<parquet::Column> cols;
      std::vector<int64_t> idx(E), len(E), dchunk(E), dfile(E), from(E), to(E), zeros(E, 0);
      for (int64_t e = 0; e < E; ++e) {
        idx[e] = e;
        len[e] = info.episodes[e].length;
        dchunk[e] = data_place[e].chunk;
        dfile[e] = data_place[e].file;
        from[e] = info.episodes[e].start;
        to[e] = info.episodes[e].start + info.episodes[e].length;
      }
      cols.push_back(IntColumn("episode_index", idx));
      parquet::Column tc;
      tc.info = {"tasks", parquet::Type::kString, true, false};
      tc.rows = E;
      tc.offsets.push_back(0);
      for (int64_t e = 0; e < E; ++e) {
        tc.str.push_back(tasks[task_of[e]]);
        tc.offsets.push_back(e + 1);
      }
      cols.push_back(std::move(tc));
      cols.push_back(IntColumn("length", len));
      cols.push_back(IntColumn("data/chunk_index", dchunk));
      cols.push_back(IntColumn("data/file_index", dfile));
      cols.push_back(IntColumn("dataset_from_index", from));
      cols.push_back(IntColumn("dataset_to_index", to));
      for (size_t c = 0; c < C; ++c) {
        std::vector<int64_t> vc(E), vf(E);
        std::vector<double> vfrom(E), vto(E);
        for (int64_t e = 0; e < E; ++e) {
          vc[e] = video_place[c][e].chunk;
          vf[e] = video_place[c][e].file;
          vfrom[e] = video_place[c][e].from_s;
          vto[e] = video_place[c][e].to_s;
        }
        const std::string pre = "videos/" + keys[c] + "/";
        cols.push_back(IntColumn(pre + "chunk_index", vc));
        cols.push_back(IntColumn(pre + "file_index", vf));
        cols.push_back(DoubleColumn(pre + "from_timestamp", parquet::Type::kDouble, vfrom));
        cols.push_back(DoubleColumn(pre + "to_timestamp", parquet::Type::kDouble, vto));
      }
      cols.push_back(IntColumn("meta/episodes/chunk_index", zeros));
      cols.push_back(IntColumn("meta/episodes/file_index", zeros));
      // per-episode stats of state and action
      for (const auto& [name, src, dim] : {std::tuple<std::string, const std::vector<float>*, int>{
                                               "observation.state", &reader.qpos(), Dq},
                                           {"action", &reader.action(), Da}}) {
        std::vector<std::string> stat_names;
        std::vector<std::vector<std::vector<double>>> values;  // [stat][episode] -> list
        for (int64_t e = 0; e < E; ++e) {
          const auto& ep = info.episodes[e];
          std::vector<double> x(src->begin() + ep.start * dim,
                                src->begin() + (ep.start + ep.length) * dim);
          ojson s = internal::VectorStats(x, ep.length, dim);
          if (stat_names.empty())
            for (const auto& kv : s.items()) stat_names.push_back(kv.key());
          values.resize(stat_names.size());
          for (size_t k = 0; k < stat_names.size(); ++k)
            values[k].push_back(s[stat_names[k]].get<std::vector<double>>());
        }
        for (size_t k = 0; k < stat_names.size(); ++k) {
          const std::string col = "stats/" + name + "/" + stat_names[k];
          if (stat_names[k] == "count") {
            parquet::Column cc;
            cc.info = {col, parquet::Type::kInt64, true, false};
            cc.rows = E;
            cc.offsets.push_back(0);
            for (int64_t e = 0; e < E; ++e) {
              cc.i64.push_back(info.episodes[e].length);
              cc.offsets.push_back(e + 1);
            }
            cols.push_back(std::move(cc));
          } else {
            cols.push_back(DoubleListColumn(col, values[k]));
          }
        }
      }
      WriteParquet(Path(root, internal::kV3EpisodesPath, 0, 0), cols);
    }
    // meta/tasks.parquet: task_index + task (pandas index, as LeRobot writes it)
    {
      std::vector<int64_t> ti;
      parquet::Column tc;
      tc.info = {"task", parquet::Type::kString, false, false};
      for (size_t k = 0; k < tasks.size(); ++k) {
        ti.push_back(static_cast<int64_t>(k));
        tc.str.push_back(tasks[k]);
      }
      tc.rows = static_cast<int64_t>(tasks.size());
      parquet::WriterOptions po;
      po.metadata.emplace_back(
          "pandas",
          R"({"index_columns": ["task"], "column_indexes": [{"name": null, "field_name": null, )"
          R"("pandas_type": "unicode", "numpy_type": "object", "metadata": {"encoding": "UTF-8"}}], )"
          R"("columns": [{"name": "task_index", "field_name": "task_index", "pandas_type": "int64", )"
          R"("numpy_type": "int64", "metadata": null}, {"name": "task", "field_name": "task", )"
          R"("pandas_type": "unicode", "numpy_type": "object", "metadata": null}], )"
          R"("creator": {"library": "d3p", "version": ")" +
              dataset::Version() + R"("}, "pandas_version": "2.0.0"})");
      WriteParquet(root + "/meta/tasks.parquet", {IntColumn("task_index", ti), tc}, po);
    }
    // meta/stats.json
    {
      ojson stats;
      auto column_stats = [&](const std::function<double(int64_t)>& f) {
        std::vector<double> x(N);
        for (int64_t i = 0; i < N; ++i) x[i] = f(i);
        return internal::VectorStats(x, N, 1);
      };
      std::vector<int64_t> ep_of(N), t_of(N);
      for (int64_t e = 0; e < E; ++e)
        for (int64_t t = 0; t < info.episodes[e].length; ++t) {
          ep_of[info.episodes[e].start + t] = e;
          t_of[info.episodes[e].start + t] = t;
        }
      stats["observation.state"] = internal::VectorStats(
          std::vector<double>(reader.qpos().begin(), reader.qpos().end()), N, Dq);
      stats["action"] = internal::VectorStats(
          std::vector<double>(reader.action().begin(), reader.action().end()), N, Da);
      for (size_t c = 0; c < C; ++c) stats[keys[c]] = internal::ImageStats(hist[c], samples);
      stats["timestamp"] = column_stats(
          [&](int64_t i) { return static_cast<double>(static_cast<float>(t_of[i] / fps)); });
      stats["frame_index"] = column_stats([&](int64_t i) { return double(t_of[i]); });
      stats["episode_index"] = column_stats([&](int64_t i) { return double(ep_of[i]); });
      stats["index"] = column_stats([&](int64_t i) { return double(i); });
      stats["task_index"] = column_stats([&](int64_t i) { return double(task_of[ep_of[i]]); });
      std::ofstream f(root + "/meta/stats.json");
      f << stats.dump(4) << "\n";
      if (!f) throw std::runtime_error(root + "/meta/stats.json: write failed");
    }
    // meta/info.json
    {
      ojson features;
      ojson state = {{"dtype", "float32"}, {"shape", {Dq}}};
      if (static_cast<int>(info.joint_names.size()) == Dq)
        state["names"] = info.joint_names;
      else
        state["names"] = nullptr;
      features["observation.state"] = state;
      features["action"] = {{"dtype", "float32"}, {"shape", {Da}}, {"names", nullptr}};
      for (size_t c = 0; c < C; ++c) {
        const dataset::CameraInfo& cam = info.cameras[c];
        ojson vi = {{"video.height", cam.height},  {"video.width", cam.width},
                    {"video.codec", o.codec},      {"video.pix_fmt", "yuv420p"},
                    {"video.is_depth_map", false}, {"video.fps", IntegralJson(fps)},
                    {"video.channels", 3},         {"has_audio", false}};
        features[keys[c]] = {{"dtype", "video"},
                             {"shape", {cam.height, cam.width, 3}},
                             {"names", {"height", "width", "channels"}},
                             {"info", vi}};
      }
      features["timestamp"] = {{"dtype", "float32"}, {"shape", {1}}, {"names", nullptr}};
      for (const char* k : {"frame_index", "episode_index", "index", "task_index"})
        features[k] = {{"dtype", "int64"}, {"shape", {1}}, {"names", nullptr}};
      if (all_success_known)
        features["next.success"] = {{"dtype", "bool"}, {"shape", {1}}, {"names", nullptr}};
      ojson j = {{"codebase_version", "v3.0"},
                 {"robot_type", o.robot_type},
                 {"total_episodes", E},
                 {"total_frames", N},
                 {"total_tasks", static_cast<int64_t>(tasks.size())},
                 {"chunks_size", o.chunks_size},
                 {"data_files_size_in_mb", IntegralJson(o.data_files_size_in_mb)},
                 {"video_files_size_in_mb", IntegralJson(o.video_files_size_in_mb)},
                 {"fps", IntegralJson(fps)},
                 {"splits", {{"train", "0:" + std::to_string(E)}}},
                 {"data_path", internal::kV3DataPath},
                 {"video_path", C ? ojson(internal::kV3VideoPath) : ojson(nullptr)},
                 {"features", features}};
      std::ofstream f(root + "/meta/info.json");
      f << j.dump(4) << "\n";
      if (!f) throw std::runtime_error(root + "/meta/info.json: write failed");
    }
  });

  LeRobotWriteReport r;
  r.out_dir = out_dir;
  r.episodes = E;
  r.frames = N;
  r.camera_frames = total_camera_frames;
  r.bytes = TreeBytes(out_dir);
  r.data_files = data_files;
  for (int64_t v : video_files) r.video_files += v;
  if (o.psnr)
    for (size_t c = 0; c < C; ++c) {
      const double mse = sq_count[c] > 0 ? sq_err[c] / sq_count[c] : 0;
      r.psnr_db.emplace_back(info.cameras[c].name,
                             mse > 0 ? 10 * std::log10(255.0 * 255.0 / mse) : 99.0);
    }
  r.seconds = clock.Seconds();
  return r;
}

}  // namespace d3p::interop
