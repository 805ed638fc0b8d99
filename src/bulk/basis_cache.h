#pragma once
/// \file basis_cache.h
/// Spectral bases shared by every reference cage of one topology. The watermark's basis is the
/// eigenvectors of the cage's combinatorial Laplacian, which depends on the connectivity alone:
/// all variants of one mesh (its levels of detail, skins, or a flood of look-alike records) need
/// one eigen-decomposition, not one each. Bounded by the bytes of the cached bases; thread-safe.
#include <cstddef>
#include <cstdint>
#include <list>
#include <map>
#include <memory>
#include <mutex>
#include <string>

#include "spectral/basis.h"
#include "watermark/mark.h"

namespace cagemark {

class BasisCache {
 public:
  BasisCache(SpectralOptions spectral, std::size_t max_bytes)
      : spectral_(spectral), max_bytes_(max_bytes) {}

  /// compute_basis(t, usable, spectral) — computed once per (topology, usable) while cached.
  /// Concurrent callers asking for the same basis wait for one computation.
  SpectralBasis basis(const Topology& t, std::size_t usable);
  /// A BasisSource for analyse_for_plan reading this cache (which must outlive it).
  BasisSource source() {
    return [this](const Topology& t, std::size_t usable) { return basis(t, usable); };
  }

  std::size_t computed() const;  ///< eigen-decompositions run so far
  std::size_t hits() const;      ///< requests answered from the cache

 private:
  struct Entry {
    std::once_flag once;
    SpectralBasis basis;
    std::size_t bytes = 0;
    std::list<std::string>::iterator pos;
  };
  SpectralOptions spectral_;
  std::size_t max_bytes_;
  mutable std::mutex mutex_;
  std::list<std::string> lru_;  ///< most recent first
  std::map<std::string, std::shared_ptr<Entry>> entries_;
  std::size_t used_ = 0, computed_ = 0, hits_ = 0;
};

}  // namespace cagemark
