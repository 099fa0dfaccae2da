// Transparent huge pages for the large arrays of an executable (the CLI and the I/O floor bench):
// a replacement of the global operator new that asks the kernel, with madvise(MADV_HUGEPAGE),
// to back the whole 2 MiB pages of every allocation of at least 4 MiB with huge pages. Where
// transparent huge pages are in "madvise" mode (as on the machine measured), a face's per-vertex
// arrays are otherwise first touched 4 KiB at a time, and on a virtual machine each such page
// fault is dear: measured on the 4-split example face (1.14M vertices), `maskle fit` 2.55 ->
// 1.46-1.51 s and the I/O floor 1.04 -> 0.20-0.22 s (docs/performance.md, "Huge pages"). It
// changes where memory comes from, not what is computed: outputs are the same bytes. Linked into
// executables only, never into the libraries (the Python module keeps its host's allocator).
#include <sys/mman.h>

#include <cstdint>
#include <cstdlib>
#include <new>

namespace {

constexpr std::uintptr_t huge_page = std::uintptr_t(2) << 20;

void* allocate(std::size_t n) {
  for (;;) {
    if (void* p = std::malloc(n == 0 ? 1 : n)) {
      if (n >= 2 * huge_page) {
        const std::uintptr_t begin = (reinterpret_cast<std::uintptr_t>(p) + huge_page - 1) & ~(huge_page - 1);
        const std::uintptr_t end = (reinterpret_cast<std::uintptr_t>(p) + n) & ~(huge_page - 1);
        // Advice only: a kernel without transparent huge pages refuses it, and nothing changes.
        if (end > begin) (void)madvise(reinterpret_cast<void*>(begin), end - begin, MADV_HUGEPAGE);
      }
      return p;
    }
    std::new_handler handler = std::get_new_handler();
    if (!handler) throw std::bad_alloc();
    handler();
  }
}

}  // namespace

void* operator new(std::size_t n) { return allocate(n); }
void* operator new[](std::size_t n) { return allocate(n); }
void* operator new(std::size_t n, const std::nothrow_t&) noexcept {
  try {
    return allocate(n);
  } catch (...) {
    return nullptr;
  }
}
void* operator new[](std::size_t n, const std::nothrow_t&) noexcept {
  try {
    return allocate(n);
  } catch (...) {
    return nullptr;
  }
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
