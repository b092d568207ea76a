#include "ingest/sim/h5.h"

#include <algorithm>
#include <cstring>
#include <stdexcept>

#include "ingest/sim/common.h"

namespace d3p::ingest::internal::sim::h5 {
namespace {

// HDF5 error stacks are per thread: silence the automatic printing on every thread we use.
void Quiet() { H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr); }

[[noreturn]] void Fail(const File& f, const std::string& obj, const std::string& msg) {
  throw std::runtime_error(f.path + ": " + obj + ": " + msg);
}

Handle OpenDataset(const File& f, const std::string& path) {
  Quiet();
  if (!Exists(f, path)) Fail(f, path, "no such dataset");
  Handle d(H5Dopen2(f.id, path.c_str(), H5P_DEFAULT));
  if (!d.valid()) Fail(f, path, "cannot open as a dataset");
  return d;
}

std::vector<int64_t> DimsOf(hid_t ds) {
  Handle space(H5Dget_space(ds));
  int n = H5Sget_simple_extent_ndims(space);
  std::vector<hsize_t> d(std::max(n, 0));
  if (n > 0) H5Sget_simple_extent_dims(space, d.data(), nullptr);
  return std::vector<int64_t>(d.begin(), d.end());
}

}  // namespace

Handle& Handle::operator=(Handle&& o) noexcept {
  if (this != &o) {
    Handle tmp(std::move(*this));
    id_ = o.id_;
    o.id_ = -1;
  }
  return *this;
}

Handle::~Handle() {
  if (id_ < 0) return;
  switch (H5Iget_type(id_)) {
    case H5I_FILE: H5Fclose(id_); break;
    case H5I_GROUP: H5Gclose(id_); break;
    case H5I_DATASET: H5Dclose(id_); break;
    case H5I_DATASPACE: H5Sclose(id_); break;
    case H5I_DATATYPE: H5Tclose(id_); break;
    case H5I_ATTR: H5Aclose(id_); break;
    default: break;
  }
}

File Open(const std::string& path) {
  Quiet();
  File f;
  f.path = path;
  f.id = Handle(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT));
  if (!f.id.valid()) throw std::runtime_error(path + ": cannot open as an HDF5 file");
  return f;
}

bool Exists(const File& f, const std::string& path) {
  Quiet();
  std::string cur;
  size_t start = path[0] == '/' ? 1 : 0;
  while (start <= path.size()) {
    size_t slash = path.find('/', start);
    std::string part = path.substr(start, slash == std::string::npos ? std::string::npos : slash - start);
    if (part.empty()) break;
    cur += "/" + part;
    if (H5Lexists(f.id, cur.c_str(), H5P_DEFAULT) <= 0) return false;
    if (slash == std::string::npos) break;
    start = slash + 1;
  }
  return true;
}

static H5O_type_t TypeOf(const File& f, const std::string& path) {
  if (!Exists(f, path)) return H5O_TYPE_UNKNOWN;
  H5O_info_t info;
  if (H5Oget_info_by_name(f.id, path.c_str(), &info, H5P_DEFAULT) < 0) return H5O_TYPE_UNKNOWN;
  return info.type;
}

bool IsGroup(const File& f, const std::string& path) { return TypeOf(f, path) == H5O_TYPE_GROUP; }
bool IsDataset(const File& f, const std::string& path) { return TypeOf(f, path) == H5O_TYPE_DATASET; }

std::vector<std::string> Children(const File& f, const std::string& group) {
  Quiet();
  if (!IsGroup(f, group)) Fail(f, group, "no such group");
  Handle g(H5Gopen2(f.id, group.c_str(), H5P_DEFAULT));
  H5G_info_t info;
  if (H5Gget_info(g, &info) < 0) Fail(f, group, "cannot list the group");
  std::vector<std::string> names;
  for (hsize_t k = 0; k < info.nlinks; ++k) {
    ssize_t n = H5Lget_name_by_idx(g, ".", H5_INDEX_NAME, H5_ITER_INC, k, nullptr, 0, H5P_DEFAULT);
    if (n < 0) Fail(f, group, "cannot read a member name");
    std::string name(static_cast<size_t>(n), '\0');
    H5Lget_name_by_idx(g, ".", H5_INDEX_NAME, H5_ITER_INC, k, name.data(), n + 1, H5P_DEFAULT);
    names.push_back(name);
  }
  std::sort(names.begin(), names.end(), NaturalLess);
  return names;
}

std::vector<int64_t> Dims(const File& f, const std::string& dataset) {
  return DimsOf(OpenDataset(f, dataset));
}

bool IsUint8(const File& f, const std::string& dataset) {
  Handle d = OpenDataset(f, dataset);
  Handle t(H5Dget_type(d));
  return H5Tget_class(t) == H5T_INTEGER && H5Tget_size(t) == 1 && H5Tget_sign(t) == H5T_SGN_NONE;
}

std::vector<float> ReadFloats(const File& f, const std::string& dataset, std::vector<int64_t>* dims) {
  Handle d = OpenDataset(f, dataset);
  Handle t(H5Dget_type(d));
  H5T_class_t cls = H5Tget_class(t);
  if (cls != H5T_FLOAT && cls != H5T_INTEGER)
    Fail(f, dataset, "holds non-numeric data (HDF5 type class " + std::to_string(cls) + ")");
  *dims = DimsOf(d);
  int64_t n = 1;
  for (int64_t s : *dims) n *= s;
  std::vector<float> out(static_cast<size_t>(n));
  if (n > 0 && H5Dread(d, H5T_NATIVE_FLOAT, H5S_ALL, H5S_ALL, H5P_DEFAULT, out.data()) < 0)
    Fail(f, dataset, "read failed");
  return out;
}

std::vector<int64_t> ReadInt64s(const File& f, const std::string& dataset, std::vector<int64_t>* dims) {
  Handle d = OpenDataset(f, dataset);
  *dims = DimsOf(d);
  int64_t n = 1;
  for (int64_t s : *dims) n *= s;
  std::vector<int64_t> out(static_cast<size_t>(n));
  if (n > 0 && H5Dread(d, H5T_NATIVE_INT64, H5S_ALL, H5S_ALL, H5P_DEFAULT, out.data()) < 0)
    Fail(f, dataset, "read failed (not integers?)");
  return out;
}

std::vector<uint8_t> ReadRowsU8(const File& f, const std::string& dataset, int64_t row,
                                int64_t count) {
  Handle d = OpenDataset(f, dataset);
  std::vector<int64_t> dims = DimsOf(d);
  if (dims.empty() || row < 0 || count < 1 || row + count > dims[0])
    Fail(f, dataset, "rows " + std::to_string(row) + ".." + std::to_string(row + count) +
                         " are out of range");
  std::vector<hsize_t> start(dims.size(), 0), cnt(dims.begin(), dims.end());
  start[0] = static_cast<hsize_t>(row);
  cnt[0] = static_cast<hsize_t>(count);
  size_t n = static_cast<size_t>(count);
  for (size_t k = 1; k < dims.size(); ++k) n *= static_cast<size_t>(dims[k]);
  std::vector<uint8_t> out(n);
  Handle space(H5Dget_space(d));
  H5Sselect_hyperslab(space, H5S_SELECT_SET, start.data(), nullptr, cnt.data(), nullptr);
  Handle mem(H5Screate_simple(static_cast<int>(cnt.size()), cnt.data(), nullptr));
  if (H5Dread(d, H5T_NATIVE_UINT8, mem, space, H5P_DEFAULT, out.data()) < 0)
    Fail(f, dataset, "read of rows " + std::to_string(row) + ".." + std::to_string(row + count) +
                         " failed");
  return out;
}

void AppendCamera(const File& f, const std::string& dataset, int64_t frames, int size,
                  dataset::CameraFrames* cam) {
  std::vector<int64_t> dims = Dims(f, dataset);
  if (!IsUint8(f, dataset)) Fail(f, dataset, "camera data is not uint8");
  bool raw = dims.size() == 4 && dims[3] == 3;
  bool packed = dims.size() == 2;
  if (!raw && !packed)
    Fail(f, dataset, "camera data has " + std::to_string(dims.size()) +
                         " dimensions; expected [T, H, W, 3] RGB or [T, L] padded JPEG rows");
  if (dims[0] < frames)
    Fail(f, dataset, std::to_string(dims[0]) + " images for " + std::to_string(frames) + " frames");
  size_t row_bytes = 1;
  for (size_t k = 1; k < dims.size(); ++k) row_bytes *= static_cast<size_t>(dims[k]);
  int64_t block = std::max<int64_t>(1, static_cast<int64_t>((64u << 20) / std::max<size_t>(row_bytes, 1)));
  for (int64_t t0 = 0; t0 < frames; t0 += block) {
    int64_t cnt = std::min(block, frames - t0);
    std::vector<uint8_t> buf = ReadRowsU8(f, dataset, t0, cnt);
    for (int64_t k = 0; k < cnt; ++k) {
      std::string where = f.path + ": " + dataset + "[" + std::to_string(t0 + k) + "]";
      const uint8_t* row = buf.data() + k * row_bytes;
      if (raw) {
        AppendFrame(row, static_cast<int>(dims[1]), static_cast<int>(dims[2]), size, cam, where);
      } else {
        Image im = DecodeImageBytes(row, row_bytes, where);
        AppendFrame(im.rgb.data(), im.height, im.width, size, cam, where);
      }
    }
  }
}

std::vector<std::string> ReadStrings(const File& f, const std::string& dataset) {
  Handle d = OpenDataset(f, dataset);
  Handle t(H5Dget_type(d));
  if (H5Tget_class(t) != H5T_STRING) Fail(f, dataset, "is not a string dataset");
  std::vector<int64_t> dims = DimsOf(d);
  size_t n = 1;
  for (int64_t s : dims) n *= static_cast<size_t>(s);
  std::vector<std::string> out;
  if (H5Tis_variable_str(t) > 0) {
    std::vector<char*> p(n, nullptr);
    Handle mt(H5Tcopy(H5T_C_S1));
    H5Tset_size(mt, H5T_VARIABLE);
    H5Tset_cset(mt, H5Tget_cset(t));
    if (n && H5Dread(d, mt, H5S_ALL, H5S_ALL, H5P_DEFAULT, p.data()) < 0) Fail(f, dataset, "read failed");
    for (char* s : p) out.emplace_back(s ? s : "");
    Handle space(H5Dget_space(d));
    H5Dvlen_reclaim(mt, space, H5P_DEFAULT, p.data());
  } else {
    size_t len = H5Tget_size(t);
    std::vector<char> buf(n * len);
    if (n && H5Dread(d, t, H5S_ALL, H5S_ALL, H5P_DEFAULT, buf.data()) < 0) Fail(f, dataset, "read failed");
    for (size_t k = 0; k < n; ++k) {
      std::string s(buf.data() + k * len, len);
      s.erase(std::find(s.begin(), s.end(), '\0'), s.end());
      out.push_back(s);
    }
  }
  return out;
}

std::string ReadStringAttr(const File& f, const std::string& obj, const std::string& name, bool* found) {
  Quiet();
  *found = false;
  if (H5Aexists_by_name(f.id, obj.c_str(), name.c_str(), H5P_DEFAULT) <= 0) return "";
  Handle a(H5Aopen_by_name(f.id, obj.c_str(), name.c_str(), H5P_DEFAULT, H5P_DEFAULT));
  Handle t(H5Aget_type(a));
  if (H5Tget_class(t) != H5T_STRING) Fail(f, obj + " attribute " + name, "is not a string");
  std::string out;
  if (H5Tis_variable_str(t) > 0) {
    char* p = nullptr;
    Handle mt(H5Tcopy(H5T_C_S1));
    H5Tset_size(mt, H5T_VARIABLE);
    H5Tset_cset(mt, H5Tget_cset(t));
    if (H5Aread(a, mt, &p) < 0) Fail(f, obj + " attribute " + name, "read failed");
    out = p ? p : "";
    H5free_memory(p);
  } else {
    std::vector<char> buf(H5Tget_size(t));
    if (H5Aread(a, t, buf.data()) < 0) Fail(f, obj + " attribute " + name, "read failed");
    out.assign(buf.begin(), std::find(buf.begin(), buf.end(), '\0'));
  }
  *found = true;
  return out;
}

bool ReadBoolAttr(const File& f, const std::string& obj, const std::string& name, bool fallback) {
  Quiet();
  if (H5Aexists_by_name(f.id, obj.c_str(), name.c_str(), H5P_DEFAULT) <= 0) return fallback;
  Handle a(H5Aopen_by_name(f.id, obj.c_str(), name.c_str(), H5P_DEFAULT, H5P_DEFAULT));
  Handle t(H5Aget_type(a));
  H5T_class_t cls = H5Tget_class(t);
  size_t size = H5Tget_size(t);
  if ((cls != H5T_ENUM && cls != H5T_INTEGER) || size > 8)
    Fail(f, obj + " attribute " + name, "is not a bool or integer");
  uint8_t buf[8] = {0};
  if (H5Aread(a, t, buf) < 0) Fail(f, obj + " attribute " + name, "read failed");
  for (size_t k = 0; k < size; ++k)
    if (buf[k]) return true;
  return false;
}

}  // namespace d3p::ingest::internal::sim::h5
