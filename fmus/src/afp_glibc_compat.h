/* Forced-include header (gcc -include): pin libm symbols to their oldest glibc version.
 *
 * A binary built against glibc >= 2.29 references exp@GLIBC_2.29 (and log, pow, exp2, log2),
 * which older target systems lack. The GLIBC_2.2.5 versions are the same routines behind a
 * compatibility wrapper, so results are unchanged while the FMU loads on older systems.
 * Only x86_64 glibc has these version nodes; elsewhere this header is empty.
 */
#ifndef AFP_GLIBC_COMPAT_H
#define AFP_GLIBC_COMPAT_H
/* __GLIBC__ is not yet defined before any system header, so test the target instead. */
#if defined(__linux__) && defined(__x86_64__) && !defined(__ANDROID__)
__asm__(".symver exp,exp@GLIBC_2.2.5");
__asm__(".symver log,log@GLIBC_2.2.5");
__asm__(".symver pow,pow@GLIBC_2.2.5");
__asm__(".symver exp2,exp2@GLIBC_2.2.5");
__asm__(".symver log2,log2@GLIBC_2.2.5");
#endif
#endif
