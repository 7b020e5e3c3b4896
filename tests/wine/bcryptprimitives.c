/* A stand-in for Windows' bcryptprimitives.dll, for the tests under Wine only (Wine 8.0 lacks
 * it; Windows 10 and later ship it). Rust's std asks it for random bytes through ProcessPrng
 * (to seed its HashMap hashers); this forwards to BCryptGenRandom with the system's preferred
 * generator. tests/tests/platform_win64.rs builds it next to the test runner; it is never part
 * of an FMU. */
#include <windows.h>
#include <bcrypt.h>

BOOL WINAPI ProcessPrng(PBYTE data, SIZE_T length);

BOOL WINAPI ProcessPrng(PBYTE data, SIZE_T length) {
    while (length > 0) {
        ULONG chunk = length > 0x40000000u ? 0x40000000u : (ULONG)length;
        if (!BCRYPT_SUCCESS(BCryptGenRandom(NULL, data, chunk, BCRYPT_USE_SYSTEM_PREFERRED_RNG)))
            return FALSE;
        data += chunk;
        length -= chunk;
    }
    return TRUE;
}
