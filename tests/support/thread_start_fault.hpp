// Fault injection for thread starts: pthread_create, interposed in the test
// executable that links thread_start_fault.cpp, fails with EAGAIN once a
// given number of starts has succeeded (as when a process hits its thread
// limit). Not with the sanitizers, which own pthread_create.
#pragma once

namespace ropegrip::test {

// Starts that still succeed before every further one fails; < 0: none fails.
void fail_thread_starts_after(int successful_starts);

}  // namespace ropegrip::test
