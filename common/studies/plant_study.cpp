#include "studies/plant_study.h"

#include <cmath>
#include <stdexcept>

#include "control/law_factory.h"
#include "studies/domain_search.h"

namespace segway {

PlantStudy study_plant(const SegwayModel& model, const ControllerSpec& base, const GridOf& grid_of,
                       const std::vector<std::pair<std::string, ControllerSpec>>& laws, const LeftOut& left_out) {
  PlantStudy st{.region = region_or_throw(model), .grid = {}, .domain = {}, .rows = {}};
  st.grid = grid_of(st.region);
  st.domain = compute_domain_for(model, base, st.region, st.grid, {}, {}, left_out);
  for (const auto& [name, spec] : laws) {
    StudyRow row;
    row.law = name;
    try {
      const auto law = make_control_law(model, spec);
      const auto map = compute_basin(model, *law, st.region, st.grid);
      row.basin_points = map.success;
      row.coverage_region = map.coverage();
      row.coverage_domain = domain_coverage(map, st.domain);
      for (const BasinPoint& pt : map.points)
        if (pt.result == BasinResult::kSuccess && (std::isnan(row.slowest_catch) || pt.time > row.slowest_catch))
          row.slowest_catch = pt.time;
    } catch (const std::domain_error& e) {
      row.refused = true;
      row.why = e.what();
    }
    st.rows.push_back(row);
  }
  return st;
}

}  // namespace segway
