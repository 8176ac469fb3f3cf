#pragma once
// A fatal signal (SIGSEGV, SIGBUS, SIGFPE, SIGILL, SIGABRT) prints the signal and the call stack
// to stderr before the process dies of it as it would have (same exit status, core file if
// enabled). Resolve the frames of the program with `addr2line -f -C -e mapfuse +OFFSET`.
// Not installed under the sanitizers, which print their own report.
#include <execinfo.h>
#include <signal.h>
#include <unistd.h>

#include <cstring>

namespace mapfuse::cli {

#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define MAPFUSE_SANITIZED 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer) || \
    __has_feature(memory_sanitizer)
#define MAPFUSE_SANITIZED 1
#endif
#endif

namespace detail {

inline void writeStderr(const char* s) {
  const ssize_t ignored = ::write(STDERR_FILENO, s, std::strlen(s));
  (void)ignored;
}

inline void onFatalSignal(int sig) {
  // Only async-signal-safe calls: write(2) and backtrace_symbols_fd (backtrace was called once
  // at installation so that it does not load its library here).
  writeStderr("mapfuse: fatal signal ");
  writeStderr(sigabbrev_np(sig) ? sigabbrev_np(sig) : "?");
  writeStderr(" (");
  writeStderr(sigdescr_np(sig) ? sigdescr_np(sig) : "?");
  writeStderr("); call stack:\n");
  void* frames[64];
  const int n = ::backtrace(frames, 64);
  ::backtrace_symbols_fd(frames, n, STDERR_FILENO);
  ::signal(sig, SIG_DFL);
  ::raise(sig);
}

}  // namespace detail

inline void installCrashReport() {
#ifndef MAPFUSE_SANITIZED
  void* warm[1];
  ::backtrace(warm, 1);
  // Its own stack, so that a stack overflow is reported too (the main thread's).
  static char alt_stack[1 << 16];
  stack_t ss{};
  ss.ss_sp = alt_stack;
  ss.ss_size = sizeof(alt_stack);
  ::sigaltstack(&ss, nullptr);
  struct sigaction sa {};
  sa.sa_handler = detail::onFatalSignal;
  sa.sa_flags = SA_ONSTACK | SA_RESETHAND;
  sigemptyset(&sa.sa_mask);
  for (const int sig : {SIGSEGV, SIGBUS, SIGFPE, SIGILL, SIGABRT}) ::sigaction(sig, &sa, nullptr);
#endif
}

}  // namespace mapfuse::cli
