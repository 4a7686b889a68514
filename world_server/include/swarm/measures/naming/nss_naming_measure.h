#pragma once
// Study 3's measure (emergent naming, spec sections 5 and 8): commitment populations, words and
// categories in the swarm, convergence, the outcome class of a run, first-word origins, contacts
// within and between populations, and neighbourhood sizes (topology).
//
// Labels come from world truth only: a word's source label is the source closest to the true
// position of the first robot seen holding it (its inventor: a word shows in its inventor's
// telemetry the step it is made, and reaches others only a step later); a robot's population
// is study 2's commitment (nss_commitment: its source estimate mapped to the world).

#include <array>
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "swarm/run/measure.h"
#include "swarm/scenario/scenario.h"
#include "swarm/measures/social_odometry/social_odometry_measure.h"

namespace swarm {

/// A word as the nss_naming telemetry carries it (the `words` lists' values; the measure reads
/// words only as identities, never their encoding).
using NamingWord = std::uint32_t;

/// Weights of the four outcome classes of a run (they sum to 1).
struct OutcomeSplit {
  double oo = 0.0;  ///< w_e and w_f both of the selected source
  double ox = 0.0;  ///< w_e of the selected source, w_f of the other
  double xo = 0.0;  ///< w_e of the other, w_f of the selected source
  double xx = 0.0;  ///< both of the other source
};

/// The selected source O: the one with more committed robots (two sources); -1 on a tie.
int selected_source(std::uint64_t committed_a, std::uint64_t committed_b);

/// Spec 5.1's outcome: w_e (label `label_e`, a source index) classified by the source selected
/// when only two words remained (`selected_e`), w_f by the one selected when one word remained
/// (`selected_f`); -1 is a tie between P_A and P_B. A tie splits the run in half over the two
/// possible selected sources (one coin for the run: both tied times take the same source), so
/// equal labels give OO/XX and different labels OX/XO, as the labels allow.
OutcomeSplit classify_outcome(int label_e, int selected_e, int label_f, int selected_f);

/// "OO", "OX", "XO" or "XX" when one class has the whole run, else "tie".
std::string outcome_name(const OutcomeSplit& split);

/// Registry name "nss_naming". Needs the telemetry of the nss_naming controller (estimate
/// numbers, "invented"; lists "inventory", "category_words", "category_sizes",
/// "category_x_mm", "category_y_mm", "category_r_mm"). Reads controller.params game,
/// stop_at_convergence, force and blind_s, and the robots' messaging range.
///
/// Convergence: minimal games, every robot holds the same single word; category game, every
/// robot holds one category per source (its categories mapped to the world, each nearest a
/// different source), each with one word, the same word for a source across the swarm. With
/// stop_at_convergence the run ends at the first tick it holds.
///
/// Time series (one row per second; counts at the row's last tick unless "per_s"):
/// words (distinct words held in the swarm), categories_mean (categories per robot),
/// committed_source_<i>, uncommitted, holding_words_source_<i> (robots holding a word labelled
/// i: P_WA, P_WB), no_word (P_W0), matching (P_M), mismatching (P_S),
/// first_word_{created,received}_{committed,uncommitted} (robots whose first word they made /
/// heard while committed / not; cumulative), contacts_within_per_s, contacts_between_per_s,
/// contacts_uncommitted_per_s (robot pairs within messaging range, summed over the second's
/// ticks: both committed to the same source, to different sources, at least one uncommitted;
/// every robot broadcasts every step after the blind period, so a contact is a message each
/// way before drops), population_moves_per_s (robots whose population A/B/U changed).
///
/// Summary: converged, convergence_time_s (null when not), outcome, outcome_split {OO, OX, XO,
/// XX}, final_word, final_word_label, second_last_word, second_last_word_label,
/// selected_when_two_words, selected_when_one_word, selected_source (at convergence; null on a
/// tie or without convergence), px_share_at_convergence (P_X / (P_O + P_X), 0.5 on a tie),
/// committed_final [per source], uncommitted_final, words_final, words_invented,
/// categories_final (categories per robot, mean), category_error_m and category_radius_m [per
/// source: over the robots, the mean distance from the centre of their category nearest that
/// source to its centre, and its mean radius], neighbourhood_within_hist and
/// neighbourhood_between_hist (robot-ticks after the blind period with k neighbours in messaging
/// range of the robot's own population / of the others, k = 0..N-1), neighbourhood_within_mean,
/// neighbourhood_between_mean.
class NssNamingMeasure : public Measure {
 public:
  /// Registry name.
  static constexpr const char* kName = "nss_naming";

  /// Estimate numbers and "invented".
  std::vector<std::string> required_numbers() const override;
  /// Reads the scenario and the telemetry layout; throws std::invalid_argument without the lists.
  void start(const MeasureContext& context) override;
  /// See the class comment.
  std::vector<std::string> columns() const override;
  /// Populations on the poses the telemetry was made at (sensed_poses).
  void observe(const Observation& observation) override;
  /// The current second's values.
  void append_row(std::string& row) override;
  /// See the class comment.
  void summarize(nlohmann::json& summary) const override;
  /// Converged and stop_at_convergence.
  bool done() const override { return stop_at_convergence_ && converged_; }

 private:
  struct WordInfo {
    int label = -1;      // source index closest to the inventor
    RobotId inventor = 0;
  };
  int label_of(const Vec2& p) const;
  void observe_minimal(const Observation& o, const std::vector<int>& population);
  void observe_category(const Observation& o);

  std::vector<SourceConfig> sources_;
  double dt_s_ = 0.1;
  double blind_s_ = 0.0;
  double range_m_ = 0.2;
  bool category_game_ = false;
  bool naming_ = true;
  bool stop_at_convergence_ = true;
  EstimateNumbers at_;
  int inventory_at_ = -1, cat_words_at_ = -1, cat_sizes_at_ = -1;
  int cat_x_at_ = -1, cat_y_at_ = -1, cat_r_at_ = -1;

  std::map<NamingWord, WordInfo> words_;   // every word seen, with its label
  std::vector<int> population_;        // per robot: -1 U, else source
  std::vector<int> last_population_;
  std::vector<bool> has_first_word_;
  std::array<std::uint64_t, 4> first_word_{{0, 0, 0, 0}};  // created/received x committed/not
  std::vector<std::uint64_t> committed_;
  std::uint64_t uncommitted_ = 0;
  std::vector<std::uint64_t> holding_;  // per label
  std::uint64_t no_word_ = 0, matching_ = 0, mismatching_ = 0;
  std::vector<NamingWord> in_use_, prev_in_use_;
  double categories_mean_ = 0.0;
  std::uint64_t contacts_within_ = 0, contacts_between_ = 0, contacts_uncommitted_ = 0;
  std::uint64_t moves_ = 0;
  std::vector<std::uint64_t> hist_within_, hist_between_;

  // Outcome bookkeeping.
  bool have_two_ = false;
  std::array<NamingWord, 2> two_{{0, 0}};
  int selected_two_ = -1;
  bool have_one_ = false;  // the pair went down to one word
  NamingWord one_word_ = 0, one_lost_ = 0;
  int one_selected_two_ = -1, one_selected_one_ = -1;

  bool converged_ = false;
  Tick convergence_tick_ = 0;
  NamingWord final_word_ = 0, second_last_word_ = 0;
  int selected_e_ = -1, selected_f_ = -1;
  bool second_last_known_ = false;
  int selected_at_convergence_ = -1;
  double px_share_ = 0.0;
  std::vector<double> category_error_m_, category_radius_m_;
  bool first_ = true;
};

}  // namespace swarm
