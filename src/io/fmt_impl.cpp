// fmt's compiled part, inside libnfoc under NFOC_LEAN_START (CMakeLists.txt): Debian ships fmt as
// a shared library only, whose loading the lean start avoids, and header-only fmt (the other way
// to avoid it) recompiles this in every file that formats. format-inl.h holds fmt's
// out-of-line definitions; the instantiations are the templates fmt/format.h declares extern or
// calls without defining (dragonbox, the locale hooks).
#ifdef NFOC_FMT_IMPL
#include <fmt/format-inl.h>

FMT_BEGIN_NAMESPACE
namespace detail {
template FMT_API auto dragonbox::to_decimal(float x) noexcept -> dragonbox::decimal_fp<float>;
template FMT_API auto dragonbox::to_decimal(double x) noexcept -> dragonbox::decimal_fp<double>;
template FMT_API locale_ref::locale_ref(const std::locale& loc);
template FMT_API auto locale_ref::get<std::locale>() const -> std::locale;
template FMT_API auto thousands_sep_impl(locale_ref) -> thousands_sep_result<char>;
template FMT_API auto decimal_point_impl(locale_ref) -> char;
template FMT_API auto thousands_sep_impl(locale_ref) -> thousands_sep_result<wchar_t>;
template FMT_API auto decimal_point_impl(locale_ref) -> wchar_t;
}  // namespace detail
FMT_END_NAMESPACE
#endif
