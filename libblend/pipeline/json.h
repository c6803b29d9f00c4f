#pragma once
// JSON form of the pipeline's options and results (nlohmann::json ADL
// serializers), so that a run's options, diagnostics and metrics have one
// spelling from C++, from the blend program and from Python.
//
//   nlohmann::json j = options;                 // to_json
//   auto o = j.get<blend::TransferOptions>();   // from_json
//
// Options: keys are the C++ field names, enums are lower-case strings
// ("geodesic", "spokes-and-rims"). from_json starts from the struct's
// defaults, so a partial object sets only what it names; an unknown key, a
// value of the wrong type or an unknown enum name throws InvalidInput naming
// the key's path ("reconstruct.arap.tolerance").
//
// Results: to_json only. It writes every scalar a result carries (counts,
// residuals, flags, warnings, per-stage seconds) and no per-vertex arrays or
// meshes; the values are those of the struct, NaN and infinities written as
// null (JSON has none).
//
// Only this header's declarations are light: the definitions, and any code
// that builds or reads a json value, include <nlohmann/json.hpp>.
#include <nlohmann/json_fwd.hpp>
#include <string>

namespace blend {

struct SegmentOptions;
struct SegmentDiagnostics;
struct SegmentResult;
struct ThinPlateOptions;
struct ThinPlateDiagnostics;
struct ThinPlateResult;
struct AutoReferenceOptions;
struct QualityGateOptions;
struct GateResult;
struct RegionOptions;
struct ParameterizeOptions;
struct ParameterizeResult;
struct MapOptions;
struct FitOptions;
struct FitTimings;
struct FitResult;
struct LatticeOptions;
struct ReconstructOptions;
struct BlendReport;
struct ReconstructResult;
struct TransferOptions;
struct TransferTimings;
struct TransferResult;
enum class SplitMethod;
enum class ScoreCombination;
enum class RotationMeasure;
enum class ThinPlateMethod;
enum class MassType;
enum class ReferenceStrategy;
enum class RegionMethod;
enum class AlignMethod;
enum class LatticePriority;
enum class BoundaryBlend;
enum class ArapInitialGuess;

#define BLEND_JSON_OPTIONS(Type)                     \
  void to_json(nlohmann::json& j, const Type& value); \
  void from_json(const nlohmann::json& j, Type& value)
#define BLEND_JSON_RESULT(Type) void to_json(nlohmann::json& j, const Type& value)

BLEND_JSON_OPTIONS(SplitMethod);
BLEND_JSON_OPTIONS(ScoreCombination);
BLEND_JSON_OPTIONS(RotationMeasure);
BLEND_JSON_OPTIONS(ThinPlateMethod);
BLEND_JSON_OPTIONS(MassType);
BLEND_JSON_OPTIONS(ReferenceStrategy);
BLEND_JSON_OPTIONS(RegionMethod);
BLEND_JSON_OPTIONS(AlignMethod);
BLEND_JSON_OPTIONS(LatticePriority);
BLEND_JSON_OPTIONS(BoundaryBlend);
BLEND_JSON_OPTIONS(ArapInitialGuess);

BLEND_JSON_OPTIONS(SegmentOptions);
BLEND_JSON_OPTIONS(ThinPlateOptions);
BLEND_JSON_OPTIONS(AutoReferenceOptions);
BLEND_JSON_OPTIONS(QualityGateOptions);
BLEND_JSON_OPTIONS(RegionOptions);
BLEND_JSON_OPTIONS(ParameterizeOptions);
BLEND_JSON_OPTIONS(MapOptions);
BLEND_JSON_OPTIONS(FitOptions);
BLEND_JSON_OPTIONS(LatticeOptions);
BLEND_JSON_OPTIONS(ReconstructOptions);
BLEND_JSON_OPTIONS(TransferOptions);

BLEND_JSON_RESULT(SegmentDiagnostics);
BLEND_JSON_RESULT(SegmentResult);
BLEND_JSON_RESULT(ThinPlateDiagnostics);
BLEND_JSON_RESULT(ThinPlateResult);
BLEND_JSON_RESULT(ParameterizeResult);
BLEND_JSON_RESULT(FitTimings);
BLEND_JSON_RESULT(FitResult);
BLEND_JSON_RESULT(GateResult);
BLEND_JSON_RESULT(BlendReport);
BLEND_JSON_RESULT(ReconstructResult);
BLEND_JSON_RESULT(TransferTimings);
BLEND_JSON_RESULT(TransferResult);

/// Replaces non-finite numbers by null, recursively.
nlohmann::json finite_json(nlohmann::json j);

/// `j` without the keys that hold wall-clock times ("seconds", "seconds_*",
/// "*_seconds"), recursively: what two runs of the same inputs and options
/// share exactly.
nlohmann::json without_timings(nlohmann::json j);

namespace solvers {

struct LinearSolverOptions;
struct SolveReport;
struct ArapOptions;
struct BiharmonicOptions;
struct CotanOptions;
struct ArapParamOptions;
struct ArapParamReport;
struct UvDistortion;
struct AlignOptions;
struct AlignResult;
enum class ArapEnergy;
enum class MassKind;
enum class ArapInit;
enum class ParamEnergy;
enum class ArapStop;
enum class AlignModel;
enum class AlignLoss;

BLEND_JSON_OPTIONS(ArapEnergy);
BLEND_JSON_OPTIONS(MassKind);
BLEND_JSON_OPTIONS(ArapInit);
BLEND_JSON_OPTIONS(ParamEnergy);
BLEND_JSON_OPTIONS(ArapStop);
BLEND_JSON_OPTIONS(AlignModel);
BLEND_JSON_OPTIONS(AlignLoss);
BLEND_JSON_OPTIONS(LinearSolverOptions);
BLEND_JSON_OPTIONS(CotanOptions);
BLEND_JSON_OPTIONS(ArapOptions);
BLEND_JSON_OPTIONS(BiharmonicOptions);
BLEND_JSON_OPTIONS(ArapParamOptions);
BLEND_JSON_OPTIONS(AlignOptions);

BLEND_JSON_RESULT(SolveReport);
BLEND_JSON_RESULT(ArapParamReport);
BLEND_JSON_RESULT(UvDistortion);
BLEND_JSON_RESULT(AlignResult);

}  // namespace solvers

#undef BLEND_JSON_OPTIONS
#undef BLEND_JSON_RESULT

}  // namespace blend
