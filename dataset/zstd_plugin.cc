// The standalone HDF5 filter plugin: build/hdf5-plugins/libd3p_h5zstd.so. Point
// HDF5_PLUGIN_PATH at that folder and h5py, h5dump or HDFView read (and write) d3p files.
#include <H5PLextern.h>

#include "dataset/zstd_filter.h"

extern "C" {
H5PL_type_t H5PLget_plugin_type(void) { return H5PL_TYPE_FILTER; }
const void* H5PLget_plugin_info(void) { return d3p::dataset::internal::ZstdFilterClass(); }
}
