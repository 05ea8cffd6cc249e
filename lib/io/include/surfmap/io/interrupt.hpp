// Ctrl-C (SIGINT), SIGTERM and SIGHUP while a command writes, or a crash (SIGABRT from a failed
// assertion, SIGSEGV, SIGBUS, SIGFPE): the folders it is still building are removed before the
// process ends, so that an interrupted run leaves nothing half-written, as a failed one does. The
// process then ends by the same signal, as it would have without surfmap's handler (a shell sees
// 130 for Ctrl-C). A forked child removes nothing: the registrations are disarmed in it.
#pragma once

#include <string>

namespace surfmap::io {

// Installs the handlers (the executable does, once, before any command runs). Without them the
// registrations below are kept but nothing acts on them.
void installInterruptCleanup();

// A folder to remove if a signal ends the process while it is registered: with everything in it
// (whole_tree), or only if it is empty by then (a parent folder the run made; emptied folders go
// after every tree, in the order registered). At most 8 at once; returns the slot to pass to
// forgetOnInterrupt, or -1 when none is free or the path is too long, in which case an interrupt
// leaves the folder behind.
int removeOnInterrupt(const std::string& folder, bool whole_tree = true);
void forgetOnInterrupt(int slot);

}  // namespace surfmap::io
