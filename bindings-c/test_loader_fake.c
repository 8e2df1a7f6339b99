/* A stand-in "libcac" for the loader's failure paths. It exports cac_version() only:
 *   CAC_LOADER_FAKE_KIND 0: the header's version (the loader must report the first missing
 *                           function, cac_version_string)
 *   CAC_LOADER_FAKE_KIND 1: the next major version (a version mismatch)
 *   CAC_LOADER_FAKE_KIND 2: an older minor version with a high patch (a version mismatch;
 *                           with MINOR 0 there is none, and it falls back to kind 1) */
#include <cac/cac.h>

#ifndef CAC_LOADER_FAKE_KIND
#define CAC_LOADER_FAKE_KIND 0
#endif

#if CAC_LOADER_FAKE_KIND == 0
#define CAC_LOADER_FAKE_VERSION CAC_VERSION_NUMBER
#elif CAC_LOADER_FAKE_KIND == 2 && CAC_VERSION_MINOR > 0
#define CAC_LOADER_FAKE_VERSION (CAC_VERSION_MAJOR * 10000 + (CAC_VERSION_MINOR - 1) * 100 + 99)
#else
#define CAC_LOADER_FAKE_VERSION ((CAC_VERSION_MAJOR + 1) * 10000 + CAC_VERSION_MINOR * 100)
#endif

CAC_API int cac_version(void) {
    return CAC_LOADER_FAKE_VERSION;
}
