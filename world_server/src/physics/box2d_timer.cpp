// Box2D 2.4 times every island of every step with gettimeofday() to fill b2Profile, which
// swarmsim never reads. On virtual machines those clock reads cost about a third of a physics
// step (measured with perf on the benchmark scenario: docs/performance.md). These definitions
// take the place of the library's b2Timer by symbol interposition: they are compiled into each
// executable that links swarm::world_server, and libbox2d's own calls bind to them.
// Box2D's profile times read as zero as a result; physics is unchanged.
#include <box2d/b2_timer.h>

b2Timer::b2Timer() = default;
void b2Timer::Reset() {}
float b2Timer::GetMilliseconds() const { return 0.0f; }
