// Fixed-size array allocated once at setup (scene build, renderer prepare). Never resized on the
// per-frame path, so rendering a frame allocates nothing (docs/style.md 2.4).
#ifndef DEEPTAM_HOST_SYNTHETIC_HEAP_ARRAY_H_
#define DEEPTAM_HOST_SYNTHETIC_HEAP_ARRAY_H_

#include <cstddef>
#include <memory>
#include <utility>

namespace deeptam {
namespace synthetic {

/// Owning array of value-initialised T. Movable, not copyable. Setup-time only.
template <typename T>
class HeapArray {
 public:
  HeapArray() = default;
  explicit HeapArray(size_t n) : data_(n ? std::make_unique<T[]>(n) : nullptr), size_(n) {}
  HeapArray(HeapArray&&) noexcept = default;
  HeapArray& operator=(HeapArray&&) noexcept = default;
  HeapArray(const HeapArray&) = delete;
  HeapArray& operator=(const HeapArray&) = delete;

  /// Reallocates (value-initialised) when the size changes; a no-op otherwise.
  void resize(size_t n) {
    if (n != size_) *this = HeapArray(n);
  }
  T* data() { return data_.get(); }
  const T* data() const { return data_.get(); }
  size_t size() const { return size_; }
  T& operator[](size_t i) { return data_[i]; }
  const T& operator[](size_t i) const { return data_[i]; }
  T* begin() { return data_.get(); }
  T* end() { return data_.get() + size_; }
  const T* begin() const { return data_.get(); }
  const T* end() const { return data_.get() + size_; }

 private:
  std::unique_ptr<T[]> data_;
  size_t size_ = 0;
};

/// Append-only list with a growable capacity, for scene construction only (never per frame).
template <typename T>
class SetupList {
 public:
  void push_back(T v) { emplace_back() = std::move(v); }
  /// Appends a value-initialised element and returns it.
  T& emplace_back() {
    if (size_ == buf_.size()) {
      HeapArray<T> bigger(buf_.size() ? buf_.size() * 2 : 16);
      for (size_t i = 0; i < size_; ++i) bigger[i] = std::move(buf_[i]);
      buf_ = std::move(bigger);
    }
    buf_[size_] = T();
    return buf_[size_++];
  }
  void clear() { size_ = 0; }
  size_t size() const { return size_; }
  T& operator[](size_t i) { return buf_[i]; }
  const T& operator[](size_t i) const { return buf_[i]; }
  T* data() { return buf_.data(); }
  const T* data() const { return buf_.data(); }
  T& back() { return buf_[size_ - 1]; }

 private:
  HeapArray<T> buf_;
  size_t size_ = 0;
};

}  // namespace synthetic
}  // namespace deeptam

#endif  // DEEPTAM_HOST_SYNTHETIC_HEAP_ARRAY_H_
