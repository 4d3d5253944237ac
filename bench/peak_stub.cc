// Non-x86 builds: the x86 peak loops do not exist (measured_peak_gmacs never calls them there).
namespace deeptam {
namespace bench {

double avx2_peak_gmacs() { return 0.0; }
double sse41_peak_gmacs() { return 0.0; }
double clock_ghz() { return 0.0; }

}  // namespace bench
}  // namespace deeptam
