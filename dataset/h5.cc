#include "dataset/h5.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zstd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <memory>
#include <sstream>

namespace d3p::dataset::internal {

void Handle::Reset() {
  if (id_ < 0) return;
  switch (H5Iget_type(id_)) {
    case H5I_FILE: H5Fclose(id_); break;
    case H5I_GROUP: H5Gclose(id_); break;
    case H5I_DATASET: H5Dclose(id_); break;
    case H5I_DATASPACE: H5Sclose(id_); break;
    case H5I_DATATYPE: H5Tclose(id_); break;
    case H5I_ATTR: H5Aclose(id_); break;
    case H5I_GENPROP_LST: H5Pclose(id_); break;
    default: break;
  }
  id_ = H5I_INVALID_HID;
}

std::mutex& Hdf5Mutex() {
  static std::mutex m;
  return m;
}

void InitHdf5() {
  static std::once_flag once;
  std::call_once(once, [] {
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
    RegisterZstdFilter();
  });
}

void Fail(const std::string& file, const std::string& object, const std::string& what) {
  std::string msg = file;
  if (!object.empty()) msg += ": " + object;
  msg += ": " + what;
  throw std::runtime_error(msg);
}

Handle OpenFile(const std::string& path, bool writable) {
  InitHdf5();
  struct stat st;
  if (stat(path.c_str(), &st) != 0) Fail(path, "", std::string("cannot open: ") + strerror(errno));
  if (S_ISDIR(st.st_mode)) Fail(path, "", "is a directory, not a d3p dataset file");
  htri_t is_h5 = H5Fis_hdf5(path.c_str());
  if (is_h5 <= 0) Fail(path, "", "not an HDF5 file (or its superblock is damaged)");
  hid_t f = H5Fopen(path.c_str(), writable ? H5F_ACC_RDWR : H5F_ACC_RDONLY, H5P_DEFAULT);
  if (f < 0) Fail(path, "", "HDF5 cannot open it: truncated or corrupt file");
  return Handle(f);
}

bool Exists(hid_t loc, const std::string& path) {
  // Walk component by component: H5Lexists fails on a missing intermediate group.
  std::string cur;
  std::stringstream ss(path);
  std::string part;
  while (std::getline(ss, part, '/')) {
    if (part.empty()) continue;
    cur += "/" + part;
    if (H5Lexists(loc, cur.c_str(), H5P_DEFAULT) <= 0) return false;
  }
  return true;
}

Handle OpenDataset(hid_t file, const std::string& file_name, const std::string& path) {
  if (!Exists(file, path)) Fail(file_name, path, "missing (not a d3p dataset, or damaged)");
  hid_t d = H5Dopen2(file, path.c_str(), H5P_DEFAULT);
  if (d < 0) Fail(file_name, path, "cannot open dataset");
  return Handle(d);
}

std::vector<hsize_t> Shape(hid_t dset) {
  Handle space(H5Dget_space(dset));
  int rank = H5Sget_simple_extent_ndims(space);
  std::vector<hsize_t> dims(rank > 0 ? rank : 0);
  if (rank > 0) H5Sget_simple_extent_dims(space, dims.data(), nullptr);
  return dims;
}

namespace {

hsize_t NumElements(const std::vector<hsize_t>& dims) {
  hsize_t n = 1;
  for (hsize_t d : dims) n *= d;
  return n;
}

template <typename T>
std::vector<T> ReadNumeric(hid_t file, const std::string& file_name, const std::string& path,
                           hid_t mem_type, H5T_class_t want) {
  Handle d = OpenDataset(file, file_name, path);
  Handle type(H5Dget_type(d));
  if (H5Tget_class(type) != want) Fail(file_name, path, "has the wrong data type");
  std::vector<T> out(NumElements(Shape(d)));
  if (!out.empty() && H5Dread(d, mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, out.data()) < 0)
    Fail(file_name, path, "read failed (truncated or corrupt data)");
  return out;
}

Handle StringType() {
  Handle t(H5Tcopy(H5T_C_S1));
  H5Tset_size(t, H5T_VARIABLE);
  H5Tset_cset(t, H5T_CSET_UTF8);
  return t;
}

}  // namespace

std::vector<float> ReadFloats(hid_t file, const std::string& file_name, const std::string& path) {
  return ReadNumeric<float>(file, file_name, path, H5T_NATIVE_FLOAT, H5T_FLOAT);
}
std::vector<int64_t> ReadInt64s(hid_t file, const std::string& file_name,
                                const std::string& path) {
  return ReadNumeric<int64_t>(file, file_name, path, H5T_NATIVE_INT64, H5T_INTEGER);
}
std::vector<int8_t> ReadInt8s(hid_t file, const std::string& file_name, const std::string& path) {
  return ReadNumeric<int8_t>(file, file_name, path, H5T_NATIVE_INT8, H5T_INTEGER);
}

std::vector<std::string> ReadStrings(hid_t file, const std::string& file_name,
                                     const std::string& path) {
  Handle d = OpenDataset(file, file_name, path);
  Handle type(H5Dget_type(d));
  if (H5Tget_class(type) != H5T_STRING) Fail(file_name, path, "is not a string dataset");
  size_t n = NumElements(Shape(d));
  std::vector<std::string> out;
  if (n == 0) return out;
  if (H5Tis_variable_str(type) > 0) {
    std::vector<char*> raw(n, nullptr);
    Handle mt = StringType();
    if (H5Dread(d, mt, H5S_ALL, H5S_ALL, H5P_DEFAULT, raw.data()) < 0)
      Fail(file_name, path, "read failed");
    for (char* s : raw) out.emplace_back(s ? s : "");
    Handle space(H5Dget_space(d));
    H5Dvlen_reclaim(mt, space, H5P_DEFAULT, raw.data());
  } else {
    size_t sz = H5Tget_size(type);
    std::vector<char> buf(n * sz);
    Handle mt(H5Tcopy(H5T_C_S1));
    H5Tset_size(mt, sz);
    if (H5Dread(d, mt, H5S_ALL, H5S_ALL, H5P_DEFAULT, buf.data()) < 0)
      Fail(file_name, path, "read failed");
    for (size_t i = 0; i < n; ++i) out.emplace_back(strnlen(&buf[i * sz], sz) ? std::string(&buf[i * sz], strnlen(&buf[i * sz], sz)) : "");
  }
  return out;
}

std::string ReadStringScalar(hid_t file, const std::string& file_name, const std::string& path) {
  std::vector<std::string> v = ReadStrings(file, file_name, path);
  if (v.size() != 1) Fail(file_name, path, "expected one string");
  return v[0];
}

bool HasAttr(hid_t file, const std::string& obj, const std::string& name) {
  return H5Aexists_by_name(file, obj.c_str(), name.c_str(), H5P_DEFAULT) > 0;
}

namespace {
Handle OpenAttr(hid_t file, const std::string& file_name, const std::string& obj,
                const std::string& name) {
  if (!HasAttr(file, obj, name)) Fail(file_name, obj, "attribute '" + name + "' missing");
  hid_t a = H5Aopen_by_name(file, obj.c_str(), name.c_str(), H5P_DEFAULT, H5P_DEFAULT);
  if (a < 0) Fail(file_name, obj, "cannot open attribute '" + name + "'");
  return Handle(a);
}
}  // namespace

std::string ReadAttrString(hid_t file, const std::string& file_name, const std::string& obj,
                           const std::string& name) {
  Handle a = OpenAttr(file, file_name, obj, name);
  Handle type(H5Aget_type(a));
  if (H5Tget_class(type) != H5T_STRING)
    Fail(file_name, obj, "attribute '" + name + "' is not a string");
  if (H5Tis_variable_str(type) > 0) {
    char* s = nullptr;
    Handle mt = StringType();
    if (H5Aread(a, mt, &s) < 0) Fail(file_name, obj, "cannot read attribute '" + name + "'");
    std::string out = s ? s : "";
    H5free_memory(s);
    return out;
  }
  size_t sz = H5Tget_size(type);
  std::vector<char> buf(sz + 1, 0);
  Handle mt(H5Tcopy(H5T_C_S1));
  H5Tset_size(mt, sz);
  if (H5Aread(a, mt, buf.data()) < 0) Fail(file_name, obj, "cannot read attribute '" + name + "'");
  return std::string(buf.data(), strnlen(buf.data(), sz));
}

int64_t ReadAttrInt(hid_t file, const std::string& file_name, const std::string& obj,
                    const std::string& name) {
  Handle a = OpenAttr(file, file_name, obj, name);
  Handle type(H5Aget_type(a));
  if (H5Tget_class(type) != H5T_INTEGER)
    Fail(file_name, obj, "attribute '" + name + "' is not an integer");
  int64_t v = 0;
  if (H5Aread(a, H5T_NATIVE_INT64, &v) < 0)
    Fail(file_name, obj, "cannot read attribute '" + name + "'");
  return v;
}

double ReadAttrDouble(hid_t file, const std::string& file_name, const std::string& obj,
                      const std::string& name) {
  Handle a = OpenAttr(file, file_name, obj, name);
  double v = 0;
  if (H5Aread(a, H5T_NATIVE_DOUBLE, &v) < 0)
    Fail(file_name, obj, "cannot read attribute '" + name + "'");
  return v;
}

namespace {
void ReplaceAttr(hid_t loc, const std::string& name) {
  if (H5Aexists(loc, name.c_str()) > 0) H5Adelete(loc, name.c_str());
}
}  // namespace

void WriteAttrString(hid_t loc, const std::string& name, const std::string& value) {
  ReplaceAttr(loc, name);
  Handle t = StringType();
  Handle space(H5Screate(H5S_SCALAR));
  Handle a(H5Acreate2(loc, name.c_str(), t, space, H5P_DEFAULT, H5P_DEFAULT));
  const char* p = value.c_str();
  if (!a.valid() || H5Awrite(a, t, &p) < 0)
    throw std::runtime_error("cannot write attribute '" + name + "'");
}

void WriteAttrInt(hid_t loc, const std::string& name, int64_t value) {
  ReplaceAttr(loc, name);
  Handle space(H5Screate(H5S_SCALAR));
  Handle a(H5Acreate2(loc, name.c_str(), H5T_STD_I64LE, space, H5P_DEFAULT, H5P_DEFAULT));
  if (!a.valid() || H5Awrite(a, H5T_NATIVE_INT64, &value) < 0)
    throw std::runtime_error("cannot write attribute '" + name + "'");
}

void WriteAttrDouble(hid_t loc, const std::string& name, double value) {
  ReplaceAttr(loc, name);
  Handle space(H5Screate(H5S_SCALAR));
  Handle a(H5Acreate2(loc, name.c_str(), H5T_IEEE_F64LE, space, H5P_DEFAULT, H5P_DEFAULT));
  if (!a.valid() || H5Awrite(a, H5T_NATIVE_DOUBLE, &value) < 0)
    throw std::runtime_error("cannot write attribute '" + name + "'");
}

Handle CreateGroups(hid_t file, const std::string& path) {
  std::string cur;
  std::stringstream ss(path);
  std::string part;
  Handle last;
  while (std::getline(ss, part, '/')) {
    if (part.empty()) continue;
    cur += "/" + part;
    if (H5Lexists(file, cur.c_str(), H5P_DEFAULT) > 0) {
      last = Handle(H5Gopen2(file, cur.c_str(), H5P_DEFAULT));
    } else {
      Handle gcpl(H5Pcreate(H5P_GROUP_CREATE));
      H5Pset_obj_track_times(gcpl, false);
      last = Handle(H5Gcreate2(file, cur.c_str(), H5P_DEFAULT, gcpl, H5P_DEFAULT));
    }
    if (!last.valid()) throw std::runtime_error("cannot create group " + cur);
  }
  return last;
}

Handle DatasetCreateProps() {
  Handle p(H5Pcreate(H5P_DATASET_CREATE));
  H5Pset_obj_track_times(p, false);
  return p;
}

void DeleteIfExists(hid_t file, const std::string& path) {
  if (Exists(file, path)) H5Ldelete(file, path.c_str(), H5P_DEFAULT);
}

namespace {
std::string ParentOf(const std::string& path) {
  size_t slash = path.rfind('/');
  return slash == 0 || slash == std::string::npos ? "/" : path.substr(0, slash);
}

void WriteSimple(hid_t file, const std::string& path, hid_t file_type, hid_t mem_type,
                 const void* data, const std::vector<hsize_t>& dims) {
  DeleteIfExists(file, path);
  std::string parent = ParentOf(path);
  if (parent != "/") CreateGroups(file, parent);
  Handle space(H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr));
  Handle dcpl = DatasetCreateProps();
  Handle d(H5Dcreate2(file, path.c_str(), file_type, space, H5P_DEFAULT, dcpl, H5P_DEFAULT));
  if (!d.valid()) throw std::runtime_error("cannot create dataset " + path);
  if (NumElements(dims) > 0 && H5Dwrite(d, mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data) < 0)
    throw std::runtime_error("cannot write dataset " + path);
}
}  // namespace

void WriteFloats(hid_t file, const std::string& path, const std::vector<float>& data,
                 std::vector<hsize_t> dims) {
  WriteSimple(file, path, H5T_IEEE_F32LE, H5T_NATIVE_FLOAT, data.data(), dims);
}
void WriteInt64s(hid_t file, const std::string& path, const std::vector<int64_t>& data) {
  WriteSimple(file, path, H5T_STD_I64LE, H5T_NATIVE_INT64, data.data(), {data.size()});
}
void WriteInt8s(hid_t file, const std::string& path, const std::vector<int8_t>& data) {
  WriteSimple(file, path, H5T_STD_I8LE, H5T_NATIVE_INT8, data.data(), {data.size()});
}
void WriteStrings(hid_t file, const std::string& path, const std::vector<std::string>& data) {
  std::vector<const char*> ptrs;
  for (const std::string& s : data) ptrs.push_back(s.c_str());
  Handle t = StringType();
  WriteSimple(file, path, t, t, ptrs.data(), {data.size()});
}
void WriteStringScalar(hid_t file, const std::string& path, const std::string& value) {
  WriteStrings(file, path, {value});
}

std::vector<uint8_t> ZstdCompress(const uint8_t* data, size_t size, int level) {
  // One compression context and one worst-case scratch buffer per thread: a fresh context per
  // frame costs more than compressing a small frame, and returning a buffer sized for the worst
  // case would keep about twice the raw bytes alive per frame. Same bytes as ZSTD_compress.
  struct Scratch {
    std::unique_ptr<ZSTD_CCtx, size_t (*)(ZSTD_CCtx*)> cctx{ZSTD_createCCtx(), ZSTD_freeCCtx};
    std::vector<uint8_t> buffer;
  };
  thread_local Scratch scratch;
  if (!scratch.cctx) throw std::runtime_error("zstd: cannot create a compression context");
  size_t bound = ZSTD_compressBound(size);
  if (scratch.buffer.size() < bound) scratch.buffer.resize(bound);
  size_t n = ZSTD_compressCCtx(scratch.cctx.get(), scratch.buffer.data(), bound, data, size, level);
  if (ZSTD_isError(n)) throw std::runtime_error(std::string("zstd: ") + ZSTD_getErrorName(n));
  return std::vector<uint8_t>(scratch.buffer.begin(), scratch.buffer.begin() + n);
}

void ZstdDecompress(const uint8_t* data, size_t size, uint8_t* out, size_t out_size) {
  size_t n = ZSTD_decompress(out, out_size, data, size);
  if (ZSTD_isError(n)) throw std::runtime_error(std::string("zstd: ") + ZSTD_getErrorName(n));
  if (n != out_size)
    throw std::runtime_error("zstd: chunk decompressed to " + std::to_string(n) +
                             " bytes, expected " + std::to_string(out_size));
}

void CopyFile(const std::string& from, const std::string& to) {
  std::ifstream in(from, std::ios::binary);
  if (!in) throw std::runtime_error(from + ": cannot open for copying");
  std::ofstream out(to, std::ios::binary | std::ios::trunc);
  if (!out) throw std::runtime_error(to + ": cannot create");
  out << in.rdbuf();
  if (!out) throw std::runtime_error(to + ": write failed (disk full?)");
}

void FsyncAndRename(const std::string& from, const std::string& to) {
  int fd = open(from.c_str(), O_RDONLY);
  if (fd < 0) throw std::runtime_error(from + ": cannot open to fsync");
  int rc = fsync(fd);
  close(fd);
  if (rc != 0) throw std::runtime_error(from + ": fsync failed");
  if (rename(from.c_str(), to.c_str()) != 0)
    throw std::runtime_error(to + ": cannot rename " + from + " over it: " + strerror(errno));
  // Persist the rename itself.
  std::string dir = to.find('/') == std::string::npos ? "." : to.substr(0, to.rfind('/'));
  if (dir.empty()) dir = "/";
  int dfd = open(dir.c_str(), O_RDONLY | O_DIRECTORY);
  if (dfd >= 0) {
    fsync(dfd);
    close(dfd);
  }
}

int64_t FileSize(const std::string& path) {
  struct stat st;
  if (stat(path.c_str(), &st) != 0) return -1;
  return st.st_size;
}

}  // namespace d3p::dataset::internal
