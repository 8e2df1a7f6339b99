// cac_train's stage-2 safety gate (agent keys stage2_gate, stage2_gate_every). The step
// check guards Q1 on replayed states, and Q1 sees about 1 / (1 - gamma) steps ahead: a
// policy that drifts into the wall later passes it. The gate tests the policy itself: its
// deterministic actions on test episodes of the training environment, from start states
// drawn at the call's start (and every stage2_gate_redraw tests) from a stream apart from
// training's. An actor that keeps fewer of
// them safe than the last accepted one is put back to that one (with its stage-2 optimizer
// state, and with stage2_gate_temperature=restore the entropy temperature it had); otherwise
// it becomes the accepted one. So within a call the number of safe test episodes never falls,
// and the call ends on an accepted actor. With stage2_gate_goal an actor as safe as the
// accepted one must also end at the goal in as many of them. With
// stage2_gate_failure=collision a test episode fails only by ending as collision_rate counts
// (contact, or a termination out of the safe set), and one that crosses the barrier goes on
// (auv_pool's barrier keeps 1 m off, which a successful episode crosses).
//
// The bar is the accepted actor's count on the call's starts, so across calls (or redraws,
// stage2_gate_redraw) an actor chosen partly by its luck on the old starts is measured again
// without it. Nothing in that chain looks back: with stage2_gate_floor=stage1, whenever the
// starts are drawn the stage-1 actor is tested on them too, and put back (keeping the
// optimizer) if it keeps more safe than the actor given, so the bar never starts below stage 1.
// With stage2_gate_backtracks=N a failed actor is not put back at once: its step from the
// accepted actor is halved, up to N times, and the first shorter step that passes is taken,
// so that training still moves when each full step of a call fails.
#ifndef CAC_CORE_STAGE2_GATE_H
#define CAC_CORE_STAGE2_GATE_H

#include <cstdint>
#include <vector>

#include "core/rl/agent.h"
#include "sim/episode.h"

namespace cac {

class Stage2Gate {
  public:
    // Active for a call of `stage` 2 with `episodes` > 0 (the agent's stage2_gate as it will
    // resolve); then the environment must have a state (else BAD_STATE naming the key), and
    // begin() needs a running episode.
    Stage2Gate(Agent &agent, sim::Episode &env, int stage, int64_t episodes);
    bool active() const { return episodes_ > 0; }

    // Draws the start states and tests the current actor, the first accepted one (or the
    // stage-1 actor, see above). The training episode goes on afterwards as if nothing ran;
    // obs is its observation.
    void begin(float *obs);
    // Tests the current actor and keeps it, or (stage2_gate_backtracks) a shorter step from
    // the accepted one that passes, or puts it back; then, unless it is the call's last test
    // (`last`), draws new starts if stage2_gate_redraw tests have passed since the last draw
    // (allocation-free).
    void check(float *obs, bool last = false);
    // Test episodes of the accepted actor that passed (stayed safe, or under
    // stage2_gate_failure=collision did not fail by collision), and of those the ones that
    // ended at the goal, of episodes().
    uint32_t accepted_safe() const { return accepted_count_.safe; }
    uint32_t accepted_goal() const { return accepted_count_.goal; }
    uint32_t episodes() const { return episodes_; }

  private:
    struct TestCount {
        uint32_t safe = 0, goal = 0;
    };
    // Draws starts and makes the current actor, or the stage-1 one under the floor, the
    // accepted one with its count on them; the training episode goes on afterwards.
    void draw(float *obs);
    // draw()'s work, between saving the training episode in training_ and restoring it.
    void draw_and_measure();
    // The current actor's counts, stopping once more than `allowed_failures` failed.
    TestCount run_tests(uint32_t allowed_failures);
    TestCount run_episode(uint32_t k);
    // More safe episodes than the accepted actor, or as many (and, with stage2_gate_goal, as
    // many at the goal).
    bool accepts(const TestCount &now) const;
    // One counted test of the current actor: true, and it is the accepted one, if it passes.
    bool passes(float *obs);
    // The actor failed: tries it at 1/2, 1/4, ... of its step from the accepted one, up to
    // stage2_gate_backtracks times, and keeps the first that passes (optimizer as trained).
    bool backtrack(float *obs);
    // After a test that threw: the training episode back, if the environment takes it.
    void restore_training(float *obs) noexcept;

    Agent &agent_;
    sim::Episode &env_;
    uint32_t episodes_ = 0;
    bool keep_goal_ = false;
    bool collision_only_ = false;       // stage2_gate_failure=collision
    bool restore_temperature_ = false;  // stage2_gate_temperature=restore
    bool floor_stage1_ = false;         // stage2_gate_floor=stage1
    uint64_t redraw_ = 0;               // stage2_gate_redraw
    uint32_t backtracks_ = 0;           // stage2_gate_backtracks
    uint64_t tests_since_draw_ = 0;
    uint64_t draws_ = 0;  // of this call: a redraw seeds apart from the call's first draw
    TestCount accepted_count_;
    size_t state_size_ = 0;
    std::vector<double> starts_, training_;  // episodes_ start states; the training episode's
    std::vector<float> obs_, next_obs_, action_;
    ActorSnapshot accepted_;
    Floats candidate_;  // the trained actor's parameters while its step is shortened
};

}  // namespace cac

#endif
