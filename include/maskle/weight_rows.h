// Dense per-vertex weight rows: #V x #J floats, row v at [v * J, (v + 1) * J).
#pragma once
#include <memory>
#include <type_traits>
#include <utility>
#include <vector>

namespace maskle {

// std::allocator, except that new elements are default-initialised: the size constructor and
// resize() of a vector of floats leave them unwritten instead of zero-filling them on the calling
// thread. The stages that make weight rows write every element in their parallel loops, so the
// array's pages are first touched there, on every thread (at 2M vertices and 8 joints the array is
// 63 MB, whose zero-filling took 0.17 s on one thread of the benchmark machine; docs/performance.md).
template <class T>
struct UninitialisedAllocator : std::allocator<T> {
  using value_type = T;
  template <class U>
  struct rebind {
    using other = UninitialisedAllocator<U>;
  };
  UninitialisedAllocator() noexcept = default;
  template <class U>
  UninitialisedAllocator(const UninitialisedAllocator<U>&) noexcept {}
  template <class U>
  void construct(U* p) noexcept(std::is_nothrow_default_constructible_v<U>) {
    ::new (static_cast<void*>(p)) U;
  }
  template <class U, class... Args>
  void construct(U* p, Args&&... args) {
    ::new (static_cast<void*>(p)) U(std::forward<Args>(args)...);
  }
};

// Every producer (transfer_weights, envelope_weights, smooth_weights) writes all of its elements.
// The allocator also serves other per-vertex arrays that one parallel or prefix pass writes in full
// (the transfer's inpainting row map, the fit's weight-region index).
using WeightRows = std::vector<float, UninitialisedAllocator<float>>;

}  // namespace maskle
