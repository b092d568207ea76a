# Simulated-demo readers (RLBench folders + native pickle, robomimic, ALOHA/ACT, D3P HDF5),
# compiled into d3p_ingest.
target_sources(d3p_ingest PRIVATE pickle.cc common.cc rlbench.cc robomimic.cc
               episode_files.cc aloha.cc d3p_hdf5.cc zarr.cc zarr_array.cc zarr_store.cc
               lerobot.cc)
target_link_libraries(d3p_ingest PRIVATE HDF5::HDF5 opencv_core opencv_imgproc opencv_imgcodecs
                      nlohmann_json::nlohmann_json PkgConfig::BLOSC ZLIB::ZLIB)
