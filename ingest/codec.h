// Internal: chunk decompression (zstd, LZ4 frame, bzip2, zlib/gzip/raw deflate) and CRC32 for
// the container and zarr readers.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace d3p::ingest::internal {

// The largest decompressed chunk a reader accepts (memory stays bounded by one chunk).
inline constexpr uint64_t kMaxChunkBytes = uint64_t{1} << 30;

// Decompresses `size` bytes compressed with `codec` ("zstd", "lz4" = LZ4 frame, "bz2", "zlib",
// "gzip", "deflate" = raw deflate as in zip entries) into
// exactly `expected` bytes in `out`. Throws std::runtime_error "CODEC: ..." when the data is
// corrupt, the size differs from `expected`, or `expected` exceeds kMaxChunkBytes.
void Decompress(const std::string& codec, const uint8_t* data, size_t size, uint64_t expected,
                std::vector<uint8_t>* out);

// Decompresses one zstd frame whose header records its content size (rosbag2 MESSAGE mode).
std::vector<uint8_t> ZstdDecompressFrame(const uint8_t* data, size_t size);

// CRC-32 (IEEE, reflected 0xEDB88320, as zlib's crc32); pass the previous value to continue.
uint32_t Crc32(const uint8_t* data, size_t size, uint32_t crc = 0);

}  // namespace d3p::ingest::internal
