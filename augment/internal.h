// Internals of d3p::augment shared by its .cc files: the counter-based RNG, the Gaussian
// sampler, and the composed warp matrix. Not part of the public API.
#pragma once

#include <cstdint>
#include <initializer_list>

namespace d3p::augment::internal {

// SplitMix64's output function (Steele, Lea, Flood 2014): a bijective 64-bit mixer.
inline uint64_t Fmix64(uint64_t z) {
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

// Hash of a seed and a key tuple; distinct tuples give unrelated values.
inline uint64_t HashKey(uint64_t seed, std::initializer_list<uint64_t> key) {
  uint64_t h = Fmix64(seed + 0x9e3779b97f4a7c15ULL);
  for (uint64_t k : key) h = Fmix64(h ^ Fmix64(k + 0x632be59bd9b4e019ULL));
  return h;
}

// SplitMix64 stream: 64 random bits per call, ~1 ns.
class SplitMix64 {
 public:
  explicit SplitMix64(uint64_t state) : state_(state) {}
  uint64_t Next() { return Fmix64(state_ += 0x9e3779b97f4a7c15ULL); }
  // Uniform in [0, 1) with 53 random bits.
  double Uniform() { return static_cast<double>(Next() >> 11) * 0x1.0p-53; }

 private:
  uint64_t state_;
};

// Standard normal variates by the ziggurat method (Marsaglia & Tsang 2000, 128 layers) on a
// SplitMix64 stream. One 64-bit draw per variate on ~99% of calls.
class Gaussian {
 public:
  explicit Gaussian(uint64_t seed) : rng_(seed) {}
  // One variate from a full 64-bit draw (53-bit uniform).
  double Next();
  // n variates, two per 64-bit draw (each from a 32-bit half: 7 bits pick the layer, 24 bits
  // the position): the fast path of the image noise.
  void Fill(float* out, int n);

 private:
  double Tail(bool negative);
  float FromBits32(uint32_t bits);
  SplitMix64 rng_;
};

}  // namespace d3p::augment::internal
