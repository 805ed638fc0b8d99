#include "bulk/basis_cache.h"

#include "core/prf.h"
#include "mesh/mesh.h"

namespace cagemark {

SpectralBasis BasisCache::basis(const Topology& t, std::size_t usable) {
  const Digest h = topology_hash(t);
  const std::string key = to_hex(h.data(), h.size()) + "/" + std::to_string(usable);
  std::shared_ptr<Entry> e;
  bool fresh = false;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    auto it = entries_.find(key);
    if (it != entries_.end()) {
      e = it->second;
      lru_.splice(lru_.begin(), lru_, e->pos);
      ++hits_;
    } else {
      e = std::make_shared<Entry>();
      lru_.push_front(key);
      e->pos = lru_.begin();
      entries_[key] = e;
      fresh = true;
    }
  }
  // Outside the lock: other topologies go on while this one is decomposed. A throw leaves the
  // once_flag unset, so the next caller tries again (and sees the same error).
  std::call_once(e->once, [&] { e->basis = compute_basis(t, usable, spectral_); });
  if (!fresh) return e->basis;
  std::lock_guard<std::mutex> lock(mutex_);
  ++computed_;
  e->bytes = static_cast<std::size_t>(e->basis.vectors.size() + e->basis.eigenvalues.size()) *
                 sizeof(double) +
             key.size() + 256;
  used_ += e->bytes;
  // Evict the least recently used bases beyond the bound (never the one just made).
  while (used_ > max_bytes_ && lru_.size() > 1) {
    auto victim = entries_.find(lru_.back());
    used_ -= victim->second->bytes;
    entries_.erase(victim);
    lru_.pop_back();
  }
  return e->basis;
}

std::size_t BasisCache::computed() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return computed_;
}

std::size_t BasisCache::hits() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return hits_;
}

}  // namespace cagemark
