#include "subdiv/weight_rows.h"

#include <opensubdiv/far/primvarRefiner.h>

#include <algorithm>
#include <string>
#include <vector>

#include "core/error.h"

namespace cagemark::subdiv_detail {
namespace {

// PrimvarRefiner only needs src[i] and dst[i] with Clear() and AddWithWeight(src, w). It fills
// each destination vertex in one go (Clear, then all its adds), so one dense accumulator for
// the row in progress suffices: Clear() of the next row flushes the previous one, sorted,
// straight into the compressed arrays of the result. Interpolate also reads finished
// destination rows (Catmull-Clark edge and vertex points use the new face points), which are
// flushed by then. Memory is what costs most here (fresh pages fault slowly on small VMs), so
// there are no triplets, no per-level mask matrices and no copies of the result.
struct SourceRow {
  int row;
};
struct SourceRows {
  SourceRow operator[](int i) const { return SourceRow{i}; }
};

class Recorder {
 public:
  Recorder(const SparseRows& src, int rows)
      : src_(src),
        out_(rows, src.cols()),
        begin_(static_cast<std::size_t>(rows), -1),
        size_(static_cast<std::size_t>(rows), 0),
        acc_(static_cast<std::size_t>(src.cols()), 0.0),
        seen_(static_cast<std::size_t>(src.cols()), 0) {
    // Reserved, not touched: room costs address space only, and saves regrowing (copying) the
    // arrays of the largest level. Mean row lengths grow at most ~1.7x per Catmull-Clark level
    // (6.3, 10.6, 13.1, 14.5 on a quad torus) and ~2x for the limit step, so 1.5x + 12 fits.
    const double mean = src.rows() ? double(src.nonZeros()) / double(src.rows()) : 1.0;
    out_.data().reserve(static_cast<Eigen::Index>((1.5 * mean + 12.0) * rows));
    order_.reserve(static_cast<std::size_t>(rows));
  }
  void start(int row) {
    flush();
    if (row < 0 || row >= out_.rows() || begin_[static_cast<std::size_t>(row)] >= 0)
      throw InternalError("OpenSubdiv visited vertex " + std::to_string(row) +
                          " twice or out of range");
    current_ = row;
  }
  // Adds w * (row of the source level) or w * (finished row of this level) to the current row.
  void add(int row, bool from_this_level, int src_row, double w) {
    if (row != current_)
      throw InternalError("OpenSubdiv filled a vertex in pieces; the recorder needs one run");
    const int* idx;
    const double* val;
    Eigen::Index n;
    if (from_this_level) {
      const auto b = begin_[static_cast<std::size_t>(src_row)];
      if (b < 0 || src_row == current_)
        throw InternalError("OpenSubdiv read a vertex of the new level before it was finished");
      idx = out_.data().indexPtr() + b;
      val = out_.data().valuePtr() + b;
      n = size_[static_cast<std::size_t>(src_row)];
    } else {
      const Eigen::Index b = src_.outerIndexPtr()[src_row];
      idx = src_.innerIndexPtr() + b;
      val = src_.valuePtr() + b;
      n = src_.outerIndexPtr()[src_row + 1] - b;
    }
    for (Eigen::Index k = 0; k < n; ++k) {
      const auto c = static_cast<std::size_t>(idx[k]);
      if (!seen_[c]) {
        seen_[c] = 1;
        touched_.push_back(idx[k]);
      }
      acc_[c] += w * val[k];
    }
  }
  void finish(SparseRows& result);

 private:
  void flush() {
    if (current_ < 0) return;
    std::sort(touched_.begin(), touched_.end());
    const auto r = static_cast<std::size_t>(current_);
    auto& data = out_.data();
    begin_[r] = data.size();
    for (int c : touched_) {
      const auto u = static_cast<std::size_t>(c);
      if (acc_[u] != 0.0) data.append(acc_[u], c);  // exact cancellations leave no entry
      acc_[u] = 0.0;
      seen_[u] = 0;
    }
    size_[r] = data.size() - begin_[r];
    order_.push_back(current_);
    touched_.clear();
    current_ = -1;
  }

  const SparseRows& src_;
  SparseRows out_;
  std::vector<Eigen::Index> begin_, size_;  // per row of out_, in the order written
  std::vector<int> order_;                  // rows in the order OpenSubdiv visited them
  std::vector<double> acc_;
  std::vector<char> seen_;
  std::vector<int> touched_;
  int current_ = -1;
};

// Rows were written in OpenSubdiv's visiting order. Limit visits vertices in index order;
// Interpolate visits face, edge, then vertex children, which with OpenSubdiv's default vertex
// order (vertex children first) is one rotation of index order: rotate the arrays in place.
// Any other order falls back to a copy.
void Recorder::finish(SparseRows& result) {
  flush();
  const auto n = static_cast<std::size_t>(out_.rows());
  if (order_.size() != n)
    throw InternalError("OpenSubdiv filled " + std::to_string(order_.size()) + " of " +
                        std::to_string(n) + " vertices");
  std::size_t k = 0;  // position in order_ where row 0 was written
  while (k < n && order_[k] != 0) ++k;
  bool rotation = k < n;
  for (std::size_t i = 0; rotation && i < n; ++i)
    rotation = order_[(k + i) % n] == static_cast<int>(i);
  if (rotation) {
    auto& data = out_.data();
    const Eigen::Index split = begin_[0], total = data.size();
    std::rotate(data.valuePtr(), data.valuePtr() + split, data.valuePtr() + total);
    std::rotate(data.indexPtr(), data.indexPtr() + split, data.indexPtr() + total);
    int* outer = out_.outerIndexPtr();
    outer[0] = 0;
    for (std::size_t r = 0; r < n; ++r) outer[r + 1] = outer[r] + static_cast<int>(size_[r]);
    result.swap(out_);  // Eigen 3.4 sparse matrices have no move: swap, never copy
    return;
  }
  SparseRows S(out_.rows(), out_.cols());
  S.reserve(out_.data().size());
  for (std::size_t r = 0; r < n; ++r) {
    S.startVec(static_cast<Eigen::Index>(r));
    for (Eigen::Index e = begin_[r]; e < begin_[r] + size_[r]; ++e)
      S.insertBack(static_cast<Eigen::Index>(r), out_.data().index(e)) = out_.data().value(e);
  }
  S.finalize();
  result.swap(S);
}

struct DestRow {
  Recorder* rec;
  int row;
  void Clear() { rec->start(row); }
  void AddWithWeight(const SourceRow& s, double w) { rec->add(row, false, s.row, w); }
  void AddWithWeight(const DestRow& s, double w) { rec->add(row, true, s.row, w); }
};
struct DestRows {
  Recorder* rec;
  DestRow operator[](int i) const { return DestRow{rec, i}; }
};

}  // namespace

void interpolate_rows(const Far::TopologyRefiner& refiner, int level, SparseRows& rows) {
  SparseRows next;
  {
    Recorder rec(rows, refiner.GetLevel(level).GetNumVertices());
    DestRows dst{&rec};
    Far::PrimvarRefinerReal<double>(refiner).Interpolate(level, SourceRows{}, dst);
    rec.finish(next);
  }
  rows.swap(next);
}

void limit_rows(const Far::TopologyRefiner& refiner, SparseRows& rows) {
  SparseRows next;
  {
    Recorder rec(rows, static_cast<int>(rows.rows()));
    DestRows dst{&rec};
    Far::PrimvarRefinerReal<double>(refiner).Limit(SourceRows{}, dst);
    rec.finish(next);
  }
  rows.swap(next);
}

}  // namespace cagemark::subdiv_detail
