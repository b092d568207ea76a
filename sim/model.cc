// Compiles a task's MJCF from the copies compiled into the library, through MuJoCo's VFS.
#include <cstring>
#include <memory>
#include <stdexcept>

#include "sim/internal.h"

namespace d3p::sim::internal {

mjModel* LoadTaskModel(const std::string& task) {
  const std::string file = task + ".xml";
  // mjVFS is ~2 MB of fixed arrays: keep it off the stack.
  auto vfs = std::make_unique<mjVFS>();
  mj_defaultVFS(vfs.get());
  bool found = false;
  for (const ModelFile& f : ModelFiles()) {
    const int size = static_cast<int>(std::strlen(f.text));
    if (mj_makeEmptyFileVFS(vfs.get(), f.name, size) != 0)
      throw std::runtime_error(std::string("sim: cannot add model file ") + f.name + " to the VFS");
    const int i = mj_findFileVFS(vfs.get(), f.name);
    std::memcpy(vfs->filedata[i], f.text, size);
    found = found || file == f.name;
  }
  if (!found) {
    mj_deleteVFS(vfs.get());
    throw std::invalid_argument("sim: no model for task '" + task + "'");
  }
  char error[1000] = "";
  mjModel* model = mj_loadXML(file.c_str(), vfs.get(), error, sizeof(error));
  mj_deleteVFS(vfs.get());
  if (!model) throw std::runtime_error("sim: model " + file + " does not compile: " + error);
  return model;
}

}  // namespace d3p::sim::internal
