#include "integrator.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace granflow::intruder
{
  const char *name(EventType e)
  {
    switch (e)
      {
        case EventType::end_time: return "end_time";
        case EventType::reached_bottom_wall: return "reached_bottom_wall";
        case EventType::reached_top_wall: return "reached_top_wall";
        case EventType::reached_moving_plate: return "reached_moving_plate";
        case EventType::reached_free_surface: return "reached_free_surface";
        case EventType::left_domain: return "left_domain";
        case EventType::entered_undefined_flow: return "entered_undefined_flow";
        case EventType::max_steps: return "max_steps";
        case EventType::step_size_underflow: return "step_size_underflow";
      }
    return "unknown";
  }

  namespace
  {
    constexpr double nan = std::numeric_limits<double>::quiet_NaN();

    struct Y
    {
      Vec3 x, v;
    };

    enum class Status
    {
      ok,
      stage_failed, // an interior stage left the region where the flow is usable
      end_failed    // the end point did
    };

    std::string fmt(double v)
    {
      std::ostringstream s;
      s.precision(10);
      s << v;
      return s.str();
    }

    /// phi_j(z) = sum_n (-z)^n / (n + j)!, j = 1, 2, 3, z >= 0 (E = e^-z):
    /// phi1 = (1 - E)/z, phi2 = (z - 1 + E)/z^2, phi3 = (z^2/2 - z + 1 - E)/z^3.
    inline void phi_functions(double z, double &E, double &p1, double &p2, double &p3)
    {
      if (z < 0.1)
        {
          E = std::exp(-z);
          // Horner form of the series, 9 terms: relative error < 1e-14 here.
          double s1 = 0., s2 = 0., s3 = 0.;
          for (int n = 8; n >= 0; --n)
            {
              s1 = 1. - z * s1 / (n + 2.);
              s2 = 1. - z * s2 / (n + 3.);
              s3 = 1. - z * s3 / (n + 4.);
            }
          p1 = s1, p2 = s2 / 2., p3 = s3 / 6.;
        }
      else
        {
          const double em1 = std::expm1(-z); // E - 1
          E                = em1 + 1.;
          p1               = -em1 / z;
          p2               = (z + em1) / (z * z);
          p3               = (0.5 * z * z - z - em1) / (z * z * z);
        }
    }

    struct Context
    {
      const BaseFlow           &flow;
      const ForceModel         &model;
      const IntegratorSettings &s;
      PreparedIntruder          pi;
      BulkGrain                 grain;
      Vec3                      g;
      Domain                    dom;
      double                    r = 0.;
      std::size_t               evals = 0;

      bool usable(const FlowState &f) const
      {
        return f.defined && f.p >= s.p_min && f.gdot >= s.gdot_min && std::isfinite(f.eta) &&
               f.eta > 0. && isfinite(f.u) && isfinite(f.grad_eta) && isfinite(f.grad_p) &&
               isfinite(f.grad_gdot);
      }

      bool coeffs(const Vec3 &x, ForceEvaluation &e)
      {
        ++evals;
        const FlowState f = flow.evaluate(x);
        if (!usable(f))
          return false;
        e = model.evaluate(f, x, g, pi, grain);
        return isfinite(e.F) && isfinite(e.K) && isfinite(e.u);
      }

      /// Boundary contact or lateral exit at x (end_time: none).
      EventType geometric_event(const Vec3 &x) const
      {
        if (!isfinite(x))
          return EventType::left_domain;
        if (x.z - r <= dom.z_bottom)
          return EventType::reached_bottom_wall;
        if (x.z + r >= dom.z_top)
          switch (dom.top)
            {
              case BoundaryKind::free_surface: return EventType::reached_free_surface;
              case BoundaryKind::moving_plate: return EventType::reached_moving_plate;
              case BoundaryKind::wall: return EventType::reached_top_wall;
            }
        if (dom.bounded_x && (x.x < dom.x_lo || x.x > dom.x_hi))
          return EventType::left_domain;
        if (dom.bounded_y && (x.y < dom.y_lo || x.y > dom.y_hi))
          return EventType::left_domain;
        return EventType::end_time;
      }

      /// Velocity-scaled error norm (<= 1: within tolerance).
      double error_norm(const Vec3 &dx, const Vec3 *dv, const Y &y) const
      {
        double e = 0.;
        for (int i = 0; i < 3; ++i)
          {
            e = std::max(e, std::abs(dx[i]) / s.abs_tol_x);
            if (dv)
              e = std::max(e, std::abs((*dv)[i]) / (s.abs_tol_v + s.rel_tol * std::abs(y.v[i])));
          }
        return std::isfinite(e) ? e : std::numeric_limits<double>::infinity();
      }

      void fill_sample(double t, const Y &y, const ForceEvaluation &e, Sample &smp) const
      {
        smp.t     = t;
        smp.x     = y.x;
        smp.v     = y.v;
        smp.lag   = y.v - e.u;
        smp.force = e.term;
        const Vec3 Fd = -hadamard(e.K, smp.lag);
        if (model.config().has(ForceTerm::stokes_drag))
          smp.force[static_cast<int>(ForceTerm::stokes_drag)] = Fd;
        if (model.config().has(ForceTerm::nw_drag))
          smp.force[static_cast<int>(ForceTerm::nw_drag)] = Fd;
      }
    };

    // ------------------------------------------------------------ inertial
    class InertialStepper
    {
    public:
      static constexpr int order = 2;
      explicit InertialStepper(Context &c) : c_(c) {}

      bool init(Y &y, const Vec3 &v0)
      {
        if (!c_.coeffs(y.x, e0_))
          return false;
        y.v = isfinite(v0) ? v0 : e0_.u;
        return true;
      }
      const ForceEvaluation &current() const { return e0_; }
      double relaxation_time() const
      {
        const double K = std::max({e0_.K.x, e0_.K.y, e0_.K.z});
        return K > 0. ? c_.pi.mass / K : std::numeric_limits<double>::infinity();
      }

      Status attempt(const Y &y, double h, bool controlled, Y &out, double &err)
      {
        err = 0.;
        ForceEvaluation e_tmp;
        if (!controlled)
          {
            const Status st = etd2(y, h, e0_, out, e_tmp);
            if (st != Status::ok)
              return st;
          }
        else
          {
            Y            full, half;
            const Status s1 = etd2(y, h, e0_, full, e_tmp);
            if (s1 != Status::ok)
              return Status::stage_failed;
            ForceEvaluation e_half;
            const Status    s2 = etd2(y, 0.5 * h, e0_, half, e_tmp);
            if (s2 != Status::ok || !c_.coeffs(half.x, e_half))
              return Status::stage_failed;
            const Status s3 = etd2(half, 0.5 * h, e_half, out, e_tmp);
            if (s3 != Status::ok)
              return s3;
            const Vec3 dx = (1. / 3.) * (out.x - full.x), dv = (1. / 3.) * (out.v - full.v);
            err           = c_.error_norm(dx, &dv, out);
          }
        return c_.coeffs(out.x, pending_) ? Status::ok : Status::end_failed;
      }
      void accept() { e0_ = pending_; }
      /// Re-initialise at an arbitrary valid state (after event location).
      bool reset(const Y &y) { return c_.coeffs(y.x, e0_); }

    private:
      /// Position after h of m v' = F - K o (v - u) with F, K, u frozen.
      void predict(const Y &y, const ForceEvaluation &e, double h, Vec3 &x) const
      {
        const double m = c_.pi.mass;
        for (int i = 0; i < 3; ++i)
          {
            const double k = e.K[i] / m, cc = e.F[i] / m + k * e.u[i];
            double       E, p1, p2, p3;
            phi_functions(k * h, E, p1, p2, p3);
            x[i] = y.x[i] + y.v[i] * h * p1 + cc * h * h * p2;
          }
      }
      /// ETD2, exponential trapezoid with a midpoint predictor:
      ///  1. predictor: freeze at x_n, half step to x_{n+1/2}, freeze there,
      ///     full step to x*_{n+1} (exponential midpoint, second order);
      ///  2. k = K/m frozen at x_{n+1/2}; the forcing c(t) linear in time
      ///     between its values c_0 at x_n and c_1 at x*_{n+1}; exact solution
      ///       v_{n+1} = v_n e^{-kh} + h [c_0 phi1 + (c_1 - c_0) phi2],
      ///       x_{n+1} = x_n + v_n h phi1 + h^2 [c_0 phi2 + (c_1 - c_0) phi3].
      ///     c_j = k (u + F/K)(x_j) where the drag is positive, so that for
      ///     kh >> 1 the result is the slow manifold v = v_t - v_t'/k with
      ///     v_t the terminal velocity (trapezoid rule on it, first inertial
      ///     correction included); c_j = F_j/m + k u_j on an axis without drag.
      Status etd2(const Y &y, double h, const ForceEvaluation &e_start, Y &out, ForceEvaluation &e_end)
      {
        Vec3 x_mid, x_pred;
        predict(y, e_start, 0.5 * h, x_mid);
        ForceEvaluation em;
        if (!c_.coeffs(x_mid, em))
          return Status::stage_failed;
        predict(y, em, h, x_pred);
        if (!isfinite(x_pred))
          return Status::stage_failed;
        if (!c_.coeffs(x_pred, e_end))
          return Status::end_failed;
        const double m = c_.pi.mass;
        for (int i = 0; i < 3; ++i)
          {
            const double k = em.K[i] / m;
            double       c0, c1;
            if (e_start.K[i] > 0. && e_end.K[i] > 0. && k > 0.)
              {
                c0 = k * (e_start.u[i] + e_start.F[i] / e_start.K[i]);
                c1 = k * (e_end.u[i] + e_end.F[i] / e_end.K[i]);
              }
            else
              {
                c0 = e_start.F[i] / m + k * e_start.u[i];
                c1 = e_end.F[i] / m + k * e_end.u[i];
              }
            double E, p1, p2, p3;
            phi_functions(k * h, E, p1, p2, p3);
            out.v[i] = y.v[i] * E + h * (c0 * p1 + (c1 - c0) * p2);
            out.x[i] = y.x[i] + y.v[i] * h * p1 + h * h * (c0 * p2 + (c1 - c0) * p3);
          }
        return isfinite(out.x) && isfinite(out.v) ? Status::ok : Status::stage_failed;
      }

      Context        &c_;
      ForceEvaluation e0_, pending_;
    };

    // ---------------------------------------------------------- overdamped
    class OverdampedStepper
    {
    public:
      static constexpr int order = 5;
      explicit OverdampedStepper(Context &c) : c_(c) {}

      bool init(Y &y, const Vec3 &)
      {
        if (!f(y.x, k1_, e0_))
          return false;
        y.v = k1_;
        return true;
      }
      const ForceEvaluation &current() const { return e0_; }
      double relaxation_time() const { return 0.; }

      Status attempt(const Y &y, double h, bool controlled, Y &out, double &err)
      {
        // Dormand & Prince (1980) 5(4), FSAL.
        static constexpr double a21 = 1. / 5., a31 = 3. / 40., a32 = 9. / 40., a41 = 44. / 45.,
                                a42 = -56. / 15., a43 = 32. / 9., a51 = 19372. / 6561.,
                                a52 = -25360. / 2187., a53 = 64448. / 6561., a54 = -212. / 729.,
                                a61 = 9017. / 3168., a62 = -355. / 33., a63 = 46732. / 5247.,
                                a64 = 49. / 176., a65 = -5103. / 18656., b1 = 35. / 384.,
                                b3 = 500. / 1113., b4 = 125. / 192., b5 = -2187. / 6784.,
                                b6 = 11. / 84., e1 = 71. / 57600., e3 = -71. / 16695.,
                                e4 = 71. / 1920., e5 = -17253. / 339200., e6 = 22. / 525.,
                                e7 = -1. / 40.;
        const Vec3 &x = y.x;
        Vec3        k2, k3, k4, k5, k6;
        ForceEvaluation e;
        err = 0.;
        if (!f(x + (h * a21) * k1_, k2, e) ||
            !f(x + h * (a31 * k1_ + a32 * k2), k3, e) ||
            !f(x + h * (a41 * k1_ + a42 * k2 + a43 * k3), k4, e) ||
            !f(x + h * (a51 * k1_ + a52 * k2 + a53 * k3 + a54 * k4), k5, e) ||
            !f(x + h * (a61 * k1_ + a62 * k2 + a63 * k3 + a64 * k4 + a65 * k5), k6, e))
          return Status::stage_failed;
        out.x = x + h * (b1 * k1_ + b3 * k3 + b4 * k4 + b5 * k5 + b6 * k6);
        if (!isfinite(out.x))
          return Status::stage_failed;
        if (!f(out.x, k7_, pending_))
          return Status::end_failed;
        out.v = k7_;
        if (controlled)
          {
            const Vec3 dx = h * (e1 * k1_ + e3 * k3 + e4 * k4 + e5 * k5 + e6 * k6 + e7 * k7_);
            err           = c_.error_norm(dx, nullptr, out);
          }
        return Status::ok;
      }
      void accept()
      {
        k1_ = k7_;
        e0_ = pending_;
      }
      bool reset(const Y &y) { return f(y.x, k1_, e0_); }

    private:
      /// dx/dt = u + F/K (the force balance solved for the velocity).
      bool f(const Vec3 &x, Vec3 &v, ForceEvaluation &e)
      {
        if (!isfinite(x) || !c_.coeffs(x, e))
          return false;
        for (int i = 0; i < 3; ++i)
          v[i] = e.u[i] + e.F[i] / e.K[i];
        return isfinite(v);
      }

      Context        &c_;
      ForceEvaluation e0_, pending_;
      Vec3            k1_, k7_;
    };

    template <class Stepper>
    void run(Context &c, const IntruderSpec &spec, Trajectory &tr)
    {
      const IntegratorSettings &s = c.s;
      Stepper                   st(c);
      Y                         y;
      y.x = spec.x0;
      if (!st.init(y, spec.v0))
        {
          // Say which of the conditions fails there.
          const FlowState f = c.flow.evaluate(spec.x0);
          std::string why;
          if (!f.defined)
            why = "the flow is undefined there: outside the layer, or p <= 0, or I = 0 (a "
                  "bed at rest, mu <= mu_s, as in the plug of horizontal-gravity plane shear): "
                  "release it where the bed flows";
          else if (!(f.p >= s.p_min))
            why = "the pressure p = " + fmt(f.p) + " is below p_min = " + fmt(s.p_min) +
                  " (near the free surface: release it deeper)";
          else if (!(f.gdot >= s.gdot_min))
            why = "the shear rate |gdot| = " + fmt(f.gdot) + " is below gdot_min = " +
                  fmt(s.gdot_min) + " (the bed is at rest there: release it where it flows, or "
                                    "lower the scene's minimum shear rate)";
          else
            why = "the flow's fields (eta, its gradient, u) are not finite there";
          throw std::invalid_argument("intruder " + std::to_string(spec.id) +
                                      " released where the base flow '" + c.flow.name() +
                                      "' is unusable, at z = " + fmt(spec.x0.z) + ": " + why);
        }
      if (s.mode == Mode::overdamped)
        {
          const Vec3 &K = st.current().K;
          if (!(K.x > 0. && K.y > 0. && K.z > 0.))
            throw std::invalid_argument("overdamped mode needs a drag with positive coefficients "
                                        "on every axis");
        }

      double t = 0., h = s.initial_step;
      auto   record = [&](double time) {
        Sample smp;
        c.fill_sample(time, y, st.current(), smp);
        tr.samples.push_back(smp);
      };
      record(0.);
      bool         recorded_last = true;
      const double out_dt        = s.output_interval;
      double       next_out      = out_dt > 0. ? out_dt : std::numeric_limits<double>::infinity();
      const double t_eps         = 1e-14 * std::max(1., s.t_end);

      tr.event.type = EventType::end_time;
      for (;;)
        {
          if (t >= s.t_end - t_eps)
            {
              tr.event = {EventType::end_time, t, ""};
              break;
            }
          if (tr.accepted >= s.max_steps)
            {
              tr.event = {EventType::max_steps, t, "max_steps = " + std::to_string(s.max_steps)};
              break;
            }
          const double h_nat = std::min(h, s.max_step);
          double       h_try = std::min({h_nat, s.t_end - t, next_out - t});
          if (!(h_try > 1e-14 * std::max(1., t)))
            {
              tr.event = {EventType::step_size_underflow, t, "step " + fmt(h_try)};
              break;
            }
          const bool clamped = h_try < h_nat;
          Y          y_new;
          double     err    = 0.;
          Status     status = st.attempt(y, h_try, s.adaptive, y_new, err);

          if (status == Status::stage_failed)
            {
              ++tr.rejected;
              h = 0.5 * h_try;
              if (h < s.event_time_tol)
                {
                  tr.event = {EventType::entered_undefined_flow, t,
                              "the base flow is unusable within " + fmt(h_try) + " ahead"};
                  break;
                }
              continue;
            }
          if (status == Status::ok && s.adaptive && err > 1.)
            {
              ++tr.rejected;
              h = h_try * std::max(0.2, 0.9 * std::pow(err, -1. / (Stepper::order + 1)));
              continue;
            }
          EventType ev = status == Status::end_failed ? EventType::entered_undefined_flow
                                                      : c.geometric_event(y_new.x);
          if (ev != EventType::end_time)
            {
              // Bisection on the step size: lo is event free, hi is not.
              double lo = 0., hi = h_try;
              Y      y_lo = y;
              while (hi - lo > s.event_time_tol && hi - lo > 1e-15 * (t + hi))
                {
                  const double mid = 0.5 * (lo + hi);
                  Y            y_mid;
                  double       e_unused;
                  const Status sm = st.attempt(y, mid, false, y_mid, e_unused);
                  EventType    em = sm == Status::ok ? c.geometric_event(y_mid.x)
                                                     : EventType::entered_undefined_flow;
                  if (em == EventType::end_time)
                    {
                      lo   = mid;
                      y_lo = y_mid;
                    }
                  else
                    {
                      hi = mid;
                      ev = em;
                    }
                }
              if (lo > 0.)
                {
                  y = y_lo;
                  t += lo;
                  ++tr.accepted;
                }
              if (!st.reset(y))
                throw std::logic_error("intruder integrator: lost a valid state after event location");
              record(t);
              recorded_last = true;
              tr.event      = {ev, t + 0.5 * (hi - lo), "located to " + fmt(hi - lo)};
              break;
            }

          // accept
          st.accept();
          const double td = st.relaxation_time();
          tr.min_relaxation_time = std::min(tr.min_relaxation_time, td);
          if (td > 0.)
            tr.max_step_over_relaxation = std::max(tr.max_step_over_relaxation, h_try / td);
          t += h_try;
          y = y_new;
          ++tr.accepted;
          recorded_last = false;
          if (out_dt == 0. || (out_dt > 0. && t >= next_out - t_eps))
            {
              record(t);
              recorded_last = true;
              if (out_dt > 0.)
                next_out = out_dt * (std::floor((t + t_eps) / out_dt) + 1.);
            }
          if (s.adaptive)
            {
              const double fac =
                err > 0. ? std::min(5., std::max(0.2, 0.9 * std::pow(err, -1. / (Stepper::order + 1))))
                         : 5.;
              h = clamped ? std::max(h_nat, h_try * fac) : h_try * fac;
            }
          else
            h = s.initial_step;
        }
      if (!recorded_last)
        record(t);
      tr.evaluations = c.evals;
    }
  } // namespace

  Trajectory integrate(const BaseFlow &flow, const ForceModel &model, const IntruderSpec &spec,
                       const IntegratorSettings &s)
  {
    if (!(s.t_end > 0.) || !std::isfinite(s.t_end))
      throw std::invalid_argument("integrator: t_end must be positive and finite");
    if (!(s.abs_tol_x > 0.) || !(s.abs_tol_v > 0.) || !(s.rel_tol >= 0.))
      throw std::invalid_argument("integrator: tolerances must be positive");
    if (!(s.initial_step > 0.) || !(s.max_step > 0.))
      throw std::invalid_argument("integrator: step sizes must be positive");
    if (s.mode == Mode::overdamped && !model.has_drag())
      throw std::invalid_argument("overdamped mode needs a drag term (stokes_drag or nw_drag)");

    Context c{flow, model, s, {}, flow.grain(), flow.gravity(), flow.domain()};
    const double z0 = std::isfinite(spec.tether_z0) ? spec.tether_z0 : spec.x0.z;
    c.pi            = model.prepare(spec.intruder, c.grain, z0); // throws on S, D, M <= 0
    c.r             = 0.5 * c.pi.d_p;

    if (!isfinite(spec.x0))
      throw std::invalid_argument("intruder " + std::to_string(spec.id) +
                                  ": non-finite release position");
    const EventType at_release = c.geometric_event(spec.x0);
    if (at_release != EventType::end_time)
      throw std::invalid_argument(
        "intruder " + std::to_string(spec.id) + " released outside the domain of '" + flow.name() +
        "': x0 = (" + fmt(spec.x0.x) + ", " + fmt(spec.x0.y) + ", " + fmt(spec.x0.z) +
        "), radius " + fmt(c.r) + "; it must satisfy " + fmt(c.dom.z_bottom) + " + r < z0 < " +
        fmt(c.dom.z_top) + " - r" + (c.dom.bounded_x || c.dom.bounded_y ? " and lie within the lateral bounds" : "") +
        " (" + name(at_release) + ")");

    Trajectory tr;
    tr.id       = spec.id;
    tr.intruder = spec.intruder;
    if (s.mode == Mode::inertial)
      run<InertialStepper>(c, spec, tr);
    else
      run<OverdampedStepper>(c, spec, tr);
    return tr;
  }

  std::vector<Trajectory> integrate_many(const BaseFlow &flow, const ForceModel &model,
                                         const std::vector<IntruderSpec> &specs,
                                         const IntegratorSettings &s)
  {
    std::vector<Trajectory> out;
    out.reserve(specs.size());
    for (const auto &sp : specs)
      out.push_back(integrate(flow, model, sp, s));
    return out;
  }

  Vec3 terminal_velocity(const BaseFlow &flow, const ForceModel &model, const Intruder &intr,
                         const Vec3 &x, double tether_z0)
  {
    const BulkGrain        grain = flow.grain();
    const PreparedIntruder pi =
      model.prepare(intr, grain, std::isfinite(tether_z0) ? tether_z0 : x.z);
    const FlowState f = flow.evaluate(x);
    if (!f.defined)
      throw std::invalid_argument("terminal_velocity: base flow undefined at z = " + fmt(x.z));
    const ForceEvaluation e = model.evaluate(f, x, flow.gravity(), pi, grain);
    Vec3                  v;
    for (int i = 0; i < 3; ++i)
      {
        if (!(e.K[i] > 0.))
          throw std::invalid_argument("terminal_velocity: no drag on axis " + std::to_string(i));
        v[i] = e.u[i] + e.F[i] / e.K[i];
      }
    return v;
  }
  std::vector<double> unwrapped_theta(const Trajectory &tr)
  {
    std::vector<double> th;
    for (const auto &s : tr.samples)
      {
        double a = std::atan2(s.x.y, s.x.x);
        if (!th.empty())
          a += 2. * M_PI * std::round((th.back() - a) / (2. * M_PI));
        th.push_back(a);
      }
    return th;
  }
} // namespace granflow::intruder
