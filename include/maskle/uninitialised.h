// An allocator for large per-vertex arrays that a parallel pass writes in full.
#pragma once
#include <memory>
#include <type_traits>
#include <utility>

namespace maskle {

// std::allocator, except that new elements are default-initialised: the size constructor and
// resize() of a vector of floats or ints leave them unwritten instead of zero-filling them on the
// calling thread. The arrays it serves are written in full by a parallel loop (weight rows,
// adjacency rows) or a single prefix pass (the transfer's inpainting row map, a mesh part's
// index), so their pages are first touched there, on every thread.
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

}  // namespace maskle
