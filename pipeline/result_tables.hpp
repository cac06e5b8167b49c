// Field tables of the result document that other documents reuse (the
// comparison's ellipses and statistics, a device history's A-E terms), so one
// schema describes them everywhere. Only for .cpp files of libraries that link
// nlohmann_json (pipeline/json_fields.hpp).
#pragma once

#include <string>
#include <vector>

#include "analysis/comparison.hpp"
#include "analysis/deviation.hpp"
#include "analysis/ellipse.hpp"
#include "analysis/ellipse_fit.hpp"
#include "pipeline/json_fields.hpp"

namespace swinglab::pipeline {

// "DeviationStats": zero offset, relative and absolute max and RMS, count.
const json_fields::Object<analysis::DeviationStats>& deviation_stats_table();

// An ellipse with its 1-sigma uncertainties: a result's fit, or a comparison's row.
struct FittedEllipse {
  const analysis::Ellipse& ellipse;
  const analysis::EllipseUncertainty& sigma;
};

// "Ellipse": cx, cy, rx, ry, phi_rad, phi_deg and sigma ("EllipseSigma"), field
// values in the unit of the document that holds it.
const json_fields::Object<FittedEllipse>& ellipse_table();

// How a document keys the five deviation terms A-E of
// delta(psi) = A + B sin psi + C cos psi + D sin 2psi + E cos 2psi.
enum class SmithKeys {
  Lower,  // "a".."e", described "A: constant (index) error, deg" (a result's "SmithCoefficients")
  Upper,  // "A".."E", described "Constant (index) error" (a device history's "SwingSmith")
};

// Adds the fields of the five terms A-E (degrees), in that order, keyed and
// described as keys says; one table of the terms' meanings serves both.
void smith_term_fields(json_fields::Object<analysis::SmithCoefficients>& object, SmithKeys keys);

// The classification vocabulary (unchanged, hard_iron, soft_iron, combined) as
// the schema's enum, for the case comparison and the device history alike.
std::vector<std::string> disturbance_names();

}  // namespace swinglab::pipeline
