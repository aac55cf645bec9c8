/* SWSPH_API marks what the library exports: the C API of swsph_c.h and the C++ API of the
 * include/swsph headers. The library is built with hidden visibility, so nothing else (its
 * internals, its private dependencies) is seen by a program linking it. SWSPH_STATIC is defined
 * for a consumer of the static library (the CMake package and pkg-config file set it). */
#ifndef SWSPH_EXPORT_H
#define SWSPH_EXPORT_H
#if defined(SWSPH_STATIC)
#define SWSPH_API
#elif defined(_WIN32)
#ifdef SWSPH_BUILDING
#define SWSPH_API __declspec(dllexport)
#else
#define SWSPH_API __declspec(dllimport)
#endif
#else
#define SWSPH_API __attribute__((visibility("default")))
#endif
#endif
