// Process-wide malloc settings of ferretd (glibc; elsewhere these do nothing). An operator's
// MALLOC_* environment variables, or the same settings in GLIBC_TUNABLES, win over both.
//
// Arenas: steps plan on whichever gRPC thread received them (planning_pool.h), and glibc gives
// every thread that allocates its own arena (up to 8 per core): a session's tree, freed in one
// arena and grown in the next, left one session at 140-300 MB of RSS instead of ~55. As many
// arenas as planning slots (at least 2) bound that (measured with MALLOC_ARENA_MAX: 2 arenas 79
// MB; 1 arena 52 MB, but 64 sessions on 2 workers then contend for it: planning p99 112 ms
// against 65).
//
// Frame-sized blocks: a sensor frame brings blocks of 1-5 MB at every step (the parsed message,
// the converted cloud, perception's buffers), freed when the step ends. glibc's own rule serves
// such a block from the heap once one was freed, but gives the free top of a heap back to the
// system once it passes twice the largest block freed (~9 MB for a 640x480 frame), which the
// frees at a step's end reach every few steps; each fresh page then costs a fault (8 us on the
// 2-core VM: 9 ms for a 4.6 MB message), and a sensor session's frames spent 7-12 ms more in a
// third of its steps. Once the server takes sensor frames, blocks below 16 MB (a 1280x720
// cloud with colour is 14.7 MB) come from the heaps and up to 32 MB of free top stay for the
// next frame. Not before: a server of measurement sessions has no such blocks to keep and
// stays on glibc's rule, under which its heaps' tops go back sooner (64 measurement sessions
// peaked at 473 MB with the thresholds fixed from the start, at 423-473 MB without: runs vary
// that much); the planner's bulk memory is not malloc's anyway (world/page_allocator.h).
//
// Thread-safety: ConfigureMalloc before the process starts its threads; KeepFrameSizedBlocks
// from any thread (glibc changes these values itself from any thread that frees).
#pragma once

namespace ferret::server {

// ferretd's start: bounds the arenas and allows KeepFrameSizedBlocks.
void ConfigureMalloc(int planning_slots);

// The first sensor frame: fixes the thresholds above once; later calls, calls in a process
// that did not call ConfigureMalloc, and calls where the operator set a threshold do nothing.
void KeepFrameSizedBlocks();

}  // namespace ferret::server
