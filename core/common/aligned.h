// Cache-line-aligned float arrays for everything the kernels stream through.
//
// Why: std::vector's storage of a large array comes from mmap with a 16-byte header, so it
// starts 16 bytes into a cache line, and then every 64-byte vector load of a weight matrix,
// an activation batch or an optimizer moment spans two lines. Aligned to 64 bytes (with
// columns of a multiple of 16 floats, as in these networks) each load reads one line, which
// makes the gradient steps faster (docs/performance.md, "Cache-line alignment").
#ifndef CAC_CORE_ALIGNED_H
#define CAC_CORE_ALIGNED_H

#include <cstddef>
#include <cstdint>
#include <new>
#include <vector>

namespace cac {

template <class T>
struct CacheLineAllocator {
    using value_type = T;
    static constexpr std::size_t kAlignment = 64;

    CacheLineAllocator() noexcept = default;
    template <class U>
    CacheLineAllocator(const CacheLineAllocator<U> &) noexcept {}

    T *allocate(std::size_t n) {
        return static_cast<T *>(::operator new(n * sizeof(T), std::align_val_t(kAlignment)));
    }
    // The unsized aligned form: the sized one needs -fsized-deallocation under clang.
    void deallocate(T *p, std::size_t) noexcept {
        ::operator delete(p, std::align_val_t(kAlignment));
    }
    template <class U>
    bool operator==(const CacheLineAllocator<U> &) const noexcept {
        return true;
    }
    template <class U>
    bool operator!=(const CacheLineAllocator<U> &) const noexcept {
        return false;
    }
};

using Floats = std::vector<float, CacheLineAllocator<float>>;
using Halves = std::vector<uint16_t, CacheLineAllocator<uint16_t>>;  // IEEE binary16 bits

}  // namespace cac

#endif
