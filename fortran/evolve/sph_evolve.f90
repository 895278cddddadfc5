!> sph_evolve: one synchronisation interval of SPH particles on block individual timesteps.
!!
!! Each particle runs the time-symmetric KDK of integrator.f90 on its own power-of-two
!! step (timestep.f90). Between step ends every particle drifts with its half-step
!! velocity; those whose step ends ("active") get density (density.f90), pressure and
!! viscous forces (hydro.f90) and self-gravity (gravity.f90) from the tree, all evaluated
!! with velocities and energies of the inactive neighbours predicted to that time.
!!
!! The black hole enters through eq. (3.16) of Tejeda et al. (2017): the SPH forces give
!! the covector F_lam = (d_lam P / rho + d_lam Phi) / omega (docs/decisions/relativistic-coupling.md):
!!   d_i P / rho = -Gamma acc_sph_i     (the SPH sum estimates -grad P / D with D = Gamma rho)
!!   d_i Phi     = -acc_grav_i
!!   d_t P / rho = (gamma - 1) [Gamma du_sph/dt - u div v - gamma u dlnGamma/dt] + Gamma v . acc_sph
!!   d_t Phi     = dPhi/dt + v . acc_grav
!! and the spacetime module returns the total acceleration; the closing half kick is
!! implicit in v with F held fixed. In Newtonian mode the same call adds -x/r^3.
!! Storage: in mid-step, u is the energy predicted to the current time (from uhalf); the
!! closing kick sets it, so at every synchronisation point it is the integrated u. The
!! rest-frame density is not stored: it is density_sph / lorentz of the last step end
!! (particles.f90 particles_derive).
!! Energy: du/dt = Gamma du_sph/dt, and the adiabatic response to the change of Gamma at
!! fixed D, u -> u (Gamma_old/Gamma_new)^(gamma - 1), exactly (eq. 3.10 with rho = D/Gamma).
!! Without a black hole (scene relax) the accelerations are Newtonian, with optional
!! damping -k v (implicit in the kick); relaxation keeps the entropy fixed,
!! u = K rho^(gamma-1)/(gamma-1) (docs/decisions/star-relaxation.md).
!!
!! Hole substeps (&numerics hole_substeps, default): a step S is split (Strang) into a half
!! kick of the force's part of the acceleration, the hole's geodesic flow over S on
!! fourth-order substeps of at most eta_o (r^3/M)^(1/2) (integrator.f90 hole_flow), and the
!! closing half kick of the force's part; the step drifts on the chord of the flow (vhalf),
!! whose end the flow reaches, and vflow holds the flow's end velocity for the closing kick
!! (docs/decisions/hole-substeps.md). A flow that fails leaves the step unsplit.
!! Timestep criteria: Courant C h / v_sig, force eta (h/|a|)^(1/2), orbital eta_o (r^3/M)^(1/2)
!! near the hole (without hole substeps); a step lengthens by at most one level at a time,
!! and the limiter keeps neighbours within &numerics limiter_levels levels (Saitoh & Makino
!! 2009), waking particles up.
module sph_evolve
   use kinds, only: dp, sp, i8
   use particles, only: particles_t, particles_permute, particles_compact
   use spacetime_interface, only: spacetime_t
   use integrator, only: implicit_kick, kdk_step, hole_flow, max_hole_substeps, integrator_options_t
   use orbits, only: radial_function
   use accretion, only: accretion_record_t, accretion_append
   use timestep, only: timestep_options_t, ticks_per_sync, step_ticks, level_for_dt, coarsest_allowed_level, orbital_timestep, &
                       step_start, next_step_end
   use tree, only: tree_t, tree_nodes_t, tree_build, tree_refresh, tree_walk, tree_nodes_near, tree_size, &
                   tree_take_order, tree_leaf_count, tree_leaf_info
   use density, only: density_solve, density_tol_default, density_err_unconverged
   use hydro, only: hydro_forces, viscosity_switch_rate, alpha_min_default, alpha_max_default, &
                    alpha_decay_default, cullen_dehnen_alpha, viscosity_cullen_dehnen, viscosity_alpha_max
   use gravity, only: gravity_tree
   use gravity_options, only: gravity_options_t
   use hydro_options, only: hydro_options_t
   use kernel, only: kernel_radius, eta_default
   use timing
   use signals, only: signal_received, signals_count_substep, stop_hook_fired
   implicit none
   private

   !> at most this fraction of particles active: refresh the tree instead of rebuilding
   real(dp), parameter :: rebuild_fraction = 0.05_dp
   !> a particle whose step fails inside capture_factor r_acc is accreted (docs/decisions/accretion.md)
   real(dp), parameter :: capture_factor = 1.5_dp
   !> the light-cone step (spacetime_interface.f90 light_cone_timestep): a half kick changes
   !! Gamma^-2 by at most this fraction of itself ...
   real(dp), parameter :: light_cone_fraction = 0.25_dp
   !> ... tested only where the cone is near, Gamma above this (elsewhere the other
   !! criteria are far stricter: a kick would have to change v by O(c))
   real(dp), parameter :: light_cone_lorentz = 1.5_dp
   !> on a stop request (SIGTERM, SIGINT) the interval is finished when the rest of it is
   !! expected to take at most this many wall seconds (the restart is then bit for bit);
   !! otherwise the run stops at the next common step boundary (stop_here)
   real(dp), parameter :: stop_wait_s = 5.0_dp
   !> ... and it stops at the first substep where every particle closes its step, or
   !! after this many wall seconds wherever it is (a queue's grace after SIGTERM is
   !! typically 30 s or more)
   real(dp), parameter :: stop_grace_s = 15.0_dp
   !> the plunge test samples R(r) on this many radii from r down to r+ + plunge_closest (r - r+)
   integer, parameter :: plunge_samples = 512
   real(dp), parameter :: plunge_closest = 1.0e-6_dp
   !> vflow of a step that is not split (its hole flow failed): no velocity is this large
   real(dp), parameter :: not_split = huge(1.0_dp)
   !> the events of one closing kick (close_step), summed into timing_t
   integer, parameter :: event_light_cone = 1, event_kick_failure = 2, event_retry = 3, event_capture = 4, &
                         n_events = 4

   !> what one SPH evolution needs to know, fixed for a run
   type, public :: sph_config_t
      real(dp) :: gamma = 5.0_dp/3.0_dp
      type(timestep_options_t) :: timestep
      type(gravity_options_t) :: gravity
      type(integrator_options_t) :: integrator
      type(hydro_options_t) :: hydro
      real(dp) :: damping = 0.0_dp          !< damping rate k in code units (a -= k v)
      !> > 0: isentropic evolution u = K rho^(gamma-1)/(gamma-1) with this K (scene relax)
      real(dp) :: isentropic_k = 0.0_dp
      real(dp) :: r_acc = 0.0_dp
      logical :: has_bh = .false.
      logical :: relativistic = .false.     !< st%relativistic(): eq. (3.16) with Gamma and omega
      logical :: limiter = .true.
      class(spacetime_t), allocatable :: st  !< the black hole's spacetime (with has_bh)
   end type sph_config_t

   !> a failed interval: status 3 for the caller
   integer, parameter, public :: sph_ok = 0, sph_failed = 3

   public :: sph_initialise, sph_advance_interval, evaluate_forces, wanted_dt, force_covector, plunging_orbit
   public :: split_steps, force_acceleration

contains

   !> forces, Gamma and du/dt of every particle at the current state (all active); sets
   !! the levels for a first interval of length dt_sync
   subroutine sph_initialise(cfg, parts, t, timer, dt_sync, ierr, msg)
      type(sph_config_t), intent(in) :: cfg
      type(particles_t), intent(inout) :: parts
      type(tree_t), intent(inout) :: t
      type(timing_t), intent(inout) :: timer
      real(dp), intent(in) :: dt_sync
      integer, intent(out) :: ierr
      character(len=*), intent(out) :: msg
      integer :: k
      real(dp) :: dt
      call start_state(cfg, parts, t, timer, ierr, msg)
      if (ierr /= 0) return
      !$omp parallel do schedule(static) private(dt)
      do k = 1, parts%n
         dt = wanted_dt(cfg, parts, k)
         parts%level(k) = min(level_for_dt(dt_sync, dt, cfg%timestep%max_level), cfg%timestep%max_level)
      end do
      !$omp end parallel do
      parts%level_interval = dt_sync
   end subroutine sph_initialise

   !> Gamma, forces, the total acceleration (eq. 3.16 with the hole) and du/dt of every
   !! particle at its present position and velocity, all active: the state a run starts
   !! from (a fresh run, and a forced synchronisation, whose checkpoint a restart starts
   !! from). The levels are left as they are.
   subroutine start_state(cfg, parts, t, timer, ierr, msg)
      type(sph_config_t), intent(in) :: cfg
      type(particles_t), intent(inout) :: parts
      type(tree_t), intent(inout) :: t
      type(timing_t), intent(inout) :: timer
      integer, intent(out) :: ierr
      character(len=*), intent(out) :: msg
      integer :: k
      parts%vpred(:, 1:parts%n) = parts%vel(:, 1:parts%n)
      parts%active(1:parts%n) = .not. parts%remove(1:parts%n)
      where (parts%alpha(1:parts%n) < cfg%hydro%alpha_min) parts%alpha(1:parts%n) = real(cfg%hydro%alpha_min, sp)
      call lorentz_all(cfg, parts)
      call evaluate_forces(cfg, parts, t, timer, .true., 0.0_dp, ierr, msg)
      if (ierr /= 0) return
      !$omp parallel do schedule(static)
      do k = 1, parts%n
         call total_acceleration(cfg, parts, k, parts%vel(:, k), parts%acc(:, k), parts%lorentz(k))
         parts%dudt(k) = parts%dudt(k)*merge(parts%lorentz(k), 1.0_dp, cfg%relativistic)
      end do
      !$omp end parallel do
   end subroutine start_state

   !> advance all particles through one synchronisation interval of length dt_sync
   !! Particles flagged for removal in a substep (accreted or captured) leave the arrays at
   !! its end, before any later sum; departed records them (time: since the interval start)
   subroutine sph_advance_interval(cfg, parts, t, timer, dt_sync, departed, ierr, msg, elapsed)
      type(sph_config_t), intent(in) :: cfg
      type(particles_t), intent(inout) :: parts
      type(tree_t), intent(inout) :: t
      type(timing_t), intent(inout) :: timer
      real(dp), intent(in) :: dt_sync
      type(accretion_record_t), intent(inout) :: departed
      integer, intent(out) :: ierr
      character(len=*), intent(out) :: msg
      !> with it, a SIGTERM or SIGINT ends the interval early, at the substep it arrives in
      !! (forced synchronisation, below); elapsed is the time advanced (dt_sync, or less)
      real(dp), intent(out), optional :: elapsed
      integer(i8) :: total, tick, t_next, s, t_start
      real(dp) :: tick_dt, dtau
      integer :: k, n_active, n_present, n_bad, n_eval, n_removed
      integer :: events(n_events), event_sum(n_events)
      integer(i8) :: n_metric
      logical :: final_substep, first_substep, forced, all_closed
      real(dp) :: wall_start

      ierr = 0
      msg = ''
      forced = .false.
      wall_start = wall_now()
      if (present(elapsed)) elapsed = dt_sync
      if (parts%n == 0) return   ! everything accreted: nothing to advance
      total = ticks_per_sync(cfg%timestep%max_level)
      tick_dt = dt_sync/real(total, dp)
      tick = 0
      first_substep = .true.
      call levels_for_interval(cfg, parts, dt_sync)
      if (cfg%timestep%global_timestep) parts%level(1:parts%n) = maxval(parts%level(1:parts%n))
      ! every particle opens a step at the synchronisation point
      call open_steps(cfg, parts, tick_dt, .true., timer)

      do while (tick < total)
         call timer_start(timer, part_timestep)
         t_next = total
         do k = 1, parts%n
            if (parts%remove(k)) cycle
            t_next = min(t_next, next_step_end(tick, parts%level(k), cfg%timestep%max_level))
         end do
         dtau = real(t_next - tick, dp)*tick_dt
         tick = t_next
         final_substep = tick == total
         n_active = 0
         n_present = 0
         !$omp parallel do schedule(static) private(s, t_start) reduction(+:n_active, n_present)
         do k = 1, parts%n
            if (parts%remove(k)) then
               parts%active(k) = .false.
               cycle
            end if
            n_present = n_present + 1
            parts%pos(:, k) = parts%pos(:, k) + dtau*parts%vhalf(:, k)
            s = step_ticks(parts%level(k), cfg%timestep%max_level)
            t_start = step_start(tick, parts%level(k), cfg%timestep%max_level)
            parts%active(k) = t_start + s == tick
            if (parts%active(k)) n_active = n_active + 1
            ! prediction to the current time (exact at the step end for active particles
            ! up to the closing kick, which the implicit iteration then solves); u holds
            ! the predicted u in mid-step (nothing reads the step-start u: the opening kick
            ! keeps it in uhalf), and the closing kick sets it
            parts%vpred(:, k) = parts%vhalf(:, k) + real(tick - t_start - s/2, dp)*tick_dt*parts%acc(:, k)
            parts%u(k) = max(parts%uhalf(k) + real(tick - t_start - s/2, dp)*tick_dt*parts%dudt(k), &
                                 0.0_dp)
            ! the density of a particle in mid-step, from the continuity equation dlnD/dt = -div v
            ! (stale densities bias the pair forces, and so the centre-of-mass motion)
            parts%density_pred(k) = parts%density_sph(k)*exp(-parts%divv(k)*real(tick - t_start, dp)*tick_dt)
         end do
         !$omp end parallel do
         call timer_stop(timer, part_timestep)

         ! the first substep of an interval always rebuilds, so that a restarted run (which
         ! starts with a fresh tree) repeats the uninterrupted one bit for bit
         ! forces at positions predicted along the parabola of each step: a particle in
         ! mid-step drifts on the chord, which lies off by tau (S - tau) a / 2; with the black
         ! hole's acceleration in a that offset would bias every pair force it takes part in
         call shift_to_predicted(cfg, parts, tick, tick_dt, 1.0_dp)
         call evaluate_forces(cfg, parts, t, timer, first_substep .or. real(n_active, dp) >= rebuild_fraction*parts%n, &
                              tick_dt, ierr, msg)
         call shift_to_predicted(cfg, parts, tick, tick_dt, -1.0_dp)
         first_substep = .false.
         if (ierr /= 0) return

         call timer_start(timer, part_metric)
         n_bad = 0
         n_metric = 0
         event_sum = 0
         !$omp parallel do schedule(dynamic, 64) private(n_eval, events) reduction(+:n_bad, n_metric, event_sum)
         do k = 1, parts%n
            if (.not. parts%active(k)) cycle
            if (.not. close_step(cfg, parts, k, tick, tick_dt, n_eval, events)) n_bad = n_bad + 1
            n_metric = n_metric + n_eval
            event_sum = event_sum + events
         end do
         !$omp end parallel do
         timer%metric_evaluations = timer%metric_evaluations + n_metric
         call count_events(timer, event_sum)
         call timer_stop(timer, part_metric)
         timer%steps = timer%steps + 1
         call signals_count_substep()
         timer%particle_updates = timer%particle_updates + n_active
         if (n_bad > 0) then
            write (msg, '(i0,a)') n_bad, ' particle(s) reached a non-finite state or a non-timelike velocity'
            ierr = sph_failed
            return
         end if

         if (cfg%timestep%global_timestep) then
            parts%level(1:parts%n) = maxval(parts%level(1:parts%n))
         else if (cfg%limiter .and. .not. final_substep) then
            ! the limiter's neighbour search (the SPH sums find theirs inside density/hydro)
            call timer_start(timer, part_neighbours)
            n_metric = 0
            call limit_neighbour_levels(cfg, parts, t, tick, tick_dt, n_metric)
            timer%metric_evaluations = timer%metric_evaluations + n_metric
            call timer_stop(timer, part_neighbours)
         end if
         call timer_start(timer, part_timestep)
         all_closed = n_active == n_present
         if (.not. final_substep .and. present(elapsed)) then
            if (stop_here(tick, total, wall_start, all_closed)) then
               call force_synchronisation(cfg, parts, tick, tick_dt)
               forced = .true.
               elapsed = real(tick, dp)*tick_dt
            end if
         end if
         if (.not. (final_substep .or. forced)) call open_steps(cfg, parts, tick_dt, .false., timer)
         ! the accreted and captured particles go now, so that no later sum sees them
         if (any(parts%remove(1:parts%n))) then
            do k = 1, parts%n
               if (parts%remove(k)) call accretion_append(departed, parts%id(k), parts%mass(k), real(tick, dp)*tick_dt)
            end do
            call particles_compact(parts, n_removed)
            if (parts%n == 0) exit
         end if
         call timer_stop(timer, part_timestep)
         if (forced) then
            ! particles that were in mid-step (a stop after stop_grace_s) carry their step
            ! start's forces and acceleration; a restart's opening kicks need them here
            if (.not. all_closed) call start_state(cfg, parts, t, timer, ierr, msg)
            ! the levels stay those of this interval (level_interval): the next one, the
            ! rest of this, converts them at its start (as a restart from the checkpoint)
            exit
         end if
      end do
   end subroutine sph_advance_interval

   !> a stop request (SIGTERM, SIGINT) at tick of total. The interval (started at wall
   !! time wall_start) is finished when its rest is expected to take at most stop_wait_s
   !! (the restart is then bit for bit). Otherwise the run stops at the first substep at
   !! which every particle has just closed its step (all_closed): a synchronised state
   !! like an output's. Only after stop_grace_s without one does it stop where it is, and
   !! force_synchronisation cuts the steps in mid-step (docs/decisions/stop-on-signal.md).
   !! The test hook (signals.f90) skips the first rule.
   logical function stop_here(tick, total, wall_start, all_closed)
      integer(i8), intent(in) :: tick, total
      real(dp), intent(in) :: wall_start
      logical, intent(in) :: all_closed
      real(dp), save :: noticed = -1.0_dp   !< wall time the request was first seen
      stop_here = .false.
      if (signal_received() == 0) return
      if (noticed < 0.0_dp) noticed = wall_now()
      if (.not. stop_hook_fired() .and. &
          wall_now() - wall_start <= stop_wait_s*real(tick, dp)/real(total - tick, dp)) return
      stop_here = all_closed .or. wall_now() - noticed > stop_grace_s
   end function stop_here

   !> the substep's step events into the run's counters
   subroutine count_events(timer, event_sum)
      type(timing_t), intent(inout) :: timer
      integer, intent(in) :: event_sum(n_events)
      timer%light_cone_failures = timer%light_cone_failures + event_sum(event_light_cone)
      timer%kick_failures = timer%kick_failures + event_sum(event_kick_failure)
      timer%kick_retries = timer%kick_retries + event_sum(event_retry)
      timer%captures = timer%captures + event_sum(event_capture)
   end subroutine count_events

   !> a forced synchronisation at the current substep (a stop was requested): the
   !! particles in mid-step end their step here with their predicted state (the position
   !! on the parabola of their step, as the forces saw it, the velocity and u of the
   !! prediction, the density from the continuity equation), first-order for that one
   !! step; the particles that just closed keep their state. Afterwards every particle is
   !! at the same time; start_state (in sph_advance_interval) then makes it a state a
   !! restart can start from, and the next interval converts the levels. (A mid-step particle
   !! sits on the chord of its step, off the parabola by tau (S - tau) a / 2; with the
   !! hole's pull in a that is up to S^2 |a| / 8, about 1e-2 R* for the envelope's steps
   !! at r ~ 100 M; docs/decisions/stop-on-signal.md, session 8.)
   subroutine force_synchronisation(cfg, parts, tick, tick_dt)
      type(sph_config_t), intent(in) :: cfg
      type(particles_t), intent(inout) :: parts
      integer(i8), intent(in) :: tick
      real(dp), intent(in) :: tick_dt
      integer :: k
      real(dp) :: no_force(0:3), acc(3), lorentz
      no_force = 0.0_dp
      call shift_to_predicted(cfg, parts, tick, tick_dt, 1.0_dp)
      !$omp parallel do schedule(static) private(acc, lorentz)
      do k = 1, parts%n
         if (parts%remove(k) .or. parts%active(k)) cycle
         parts%vel(:, k) = parts%vpred(:, k)
         parts%density_sph(k) = parts%density_pred(k)
         if (cfg%relativistic) then
            ! the closing kick's u (Gamma_old/Gamma_new)^(gamma - 1) for the part of the
            ! step done (start_state then takes Gamma at this state)
            call cfg%st%acceleration(parts%pos(:, k), parts%vel(:, k), no_force, acc, lorentz)
            parts%u(k) = parts%u(k)*exp(-(cfg%gamma - 1.0_dp)*log(lorentz/parts%lorentz(k)))
         end if
      end do
      !$omp end parallel do
   end subroutine force_synchronisation

   !> the levels for an interval of length dt_sync. Levels halve the interval they were
   !! set in (parts%level_interval): in one of another length (the rest of an interval
   !! after a stop, an output interval after a shorter first one, the interval after a
   !! short last one before t_end) every step keeps its length, rounded down to the new
   !! grid. Carried as they were, the steps of the whole star would scale at once with
   !! the ratio of the two intervals (7.7x at pericentre after a stop: the spurious
   !! stripping of docs/decisions/levels-across-intervals.md). Lengths equal to a few
   !! ulps keep their levels (level_for_dt's tolerance), bit for bit.
   subroutine levels_for_interval(cfg, parts, dt_sync)
      type(sph_config_t), intent(in) :: cfg
      type(particles_t), intent(inout) :: parts
      real(dp), intent(in) :: dt_sync
      if (parts%level_interval > 0.0_dp .and. parts%level_interval /= dt_sync) &
         call keep_step_lengths(cfg, parts, dt_sync, parts%level_interval/real(ticks_per_sync(cfg%timestep%max_level), dp))
      parts%level_interval = dt_sync
   end subroutine levels_for_interval

   !> the levels, for an interval of length interval, of the steps each particle takes
   !! now (old_tick: the tick of the interval the levels were set in): the longest steps
   !! of the new grid that are no longer than the present ones
   subroutine keep_step_lengths(cfg, parts, interval, old_tick)
      type(sph_config_t), intent(in) :: cfg
      type(particles_t), intent(inout) :: parts
      real(dp), intent(in) :: interval, old_tick
      integer :: k
      real(dp) :: step
      do k = 1, parts%n
         step = real(step_ticks(parts%level(k), cfg%timestep%max_level), dp)*old_tick
         parts%level(k) = min(level_for_dt(interval, step, cfg%timestep%max_level), cfg%timestep%max_level)
      end do
   end subroutine keep_step_lengths

   !> add (sign = 1) or remove (sign = -1) the chord-to-parabola offset of the particles in
   !! mid-step, -tau (S - tau) acc / 2 (tau: time into the step of length S)
   subroutine shift_to_predicted(cfg, parts, tick, tick_dt, sign)
      type(sph_config_t), intent(in) :: cfg
      type(particles_t), intent(inout) :: parts
      integer(i8), intent(in) :: tick
      real(dp), intent(in) :: tick_dt, sign
      real(dp) :: tau, step
      integer :: k
      !$omp parallel do schedule(static) private(tau, step)
      do k = 1, parts%n
         if (parts%active(k) .or. parts%remove(k)) cycle
         tau = real(tick - step_start(tick, parts%level(k), cfg%timestep%max_level), dp)*tick_dt
         step = real(step_ticks(parts%level(k), cfg%timestep%max_level), dp)*tick_dt
         parts%pos(:, k) = parts%pos(:, k) - sign*0.5_dp*tau*(step - tau)*parts%acc(:, k)
      end do
      !$omp end parallel do
   end subroutine shift_to_predicted

   !> the opening kicks of every particle (all) or of the active ones, on their levels
   subroutine open_steps(cfg, parts, tick_dt, all, timer)
      type(sph_config_t), intent(in) :: cfg
      type(particles_t), intent(inout) :: parts
      real(dp), intent(in) :: tick_dt
      logical, intent(in) :: all
      type(timing_t), intent(inout) :: timer
      integer(i8) :: n_metric
      integer :: k
      n_metric = 0
      !$omp parallel do schedule(dynamic, 64) reduction(+:n_metric)
      do k = 1, parts%n
         if (.not. (all .or. parts%active(k))) cycle
         call open_step(cfg, parts, k, real(step_ticks(parts%level(k), cfg%timestep%max_level), dp)*tick_dt, n_metric)
      end do
      !$omp end parallel do
      timer%metric_evaluations = timer%metric_evaluations + n_metric
   end subroutine open_steps

   !> opening half kick of a step of length dt; with hole substeps, also the hole's flow
   !! over the step (see the header), n_eval counting its acceleration evaluations
   subroutine open_step(cfg, parts, k, dt, n_eval)
      type(sph_config_t), intent(in) :: cfg
      type(particles_t), intent(inout) :: parts
      integer, intent(in) :: k
      real(dp), intent(in) :: dt
      integer(i8), intent(inout) :: n_eval
      if (parts%remove(k)) then
         parts%vhalf(:, k) = 0.0_dp
         return
      end if
      parts%uhalf(k) = max(parts%u(k) + 0.5_dp*dt*parts%dudt(k), 0.0_dp)
      call open_kick(cfg, parts, k, parts%pos(:, k), dt, n_eval)
   end subroutine open_step

   !> the opening kick's velocities of particle k for a step of length dt from x0 (the
   !! position at the step's start): vhalf, and with hole substeps the flow's chord as vhalf
   !! and its end velocity vflow (see the header)
   subroutine open_kick(cfg, parts, k, x0, dt, n_eval)
      type(sph_config_t), intent(in) :: cfg
      type(particles_t), intent(inout) :: parts
      integer, intent(in) :: k
      real(dp), intent(in) :: x0(3), dt
      integer(i8), intent(inout) :: n_eval
      real(dp), parameter :: no_force(0:3) = 0.0_dp
      real(dp) :: x(3), w(3), a_hole(3), lorentz
      integer :: n_sub, evaluations
      logical :: ok
      parts%vhalf(:, k) = parts%vel(:, k) + 0.5_dp*dt*parts%acc(:, k)
      if (.not. split_steps(cfg)) return
      x = x0
      evaluations = 2
      ! the force's half kick: acc - a(x, v, 0) is the force's part of eq. (3.16)
      call cfg%st%acceleration(x, parts%vel(:, k), no_force, a_hole, lorentz)
      w = parts%vel(:, k) + 0.5_dp*dt*(parts%acc(:, k) - a_hole)
      call cfg%st%acceleration(x, w, no_force, a_hole, lorentz)
      n_sub = hole_substep_count(cfg, x, dt)
      call hole_flow(cfg%st, x, w, a_hole, lorentz, dt, n_sub, cfg%integrator%kick_tolerance, ok, evaluations)
      n_eval = n_eval + evaluations
      ok = ok .and. lorentz > 0.0_dp .and. all(abs(x) <= huge(1.0_dp)) .and. all(abs(w) <= huge(1.0_dp))
      if (ok) then
         parts%vhalf(:, k) = (x - x0)/dt
         parts%vflow(:, k) = w
      else
         ! the flow failed (near the horizon): this step is not split (close_step)
         parts%vflow(:, k) = not_split
      end if
   end subroutine open_kick

   !> whether steps are split around the hole's flow (hole substeps)
   pure logical function split_steps(cfg)
      type(sph_config_t), intent(in) :: cfg
      split_steps = cfg%has_bh .and. cfg%integrator%hole_substeps
   end function split_steps

   !> substeps of the hole's flow over a step dt from x: each at most the orbital step
   pure integer function hole_substep_count(cfg, x, dt) result(n_sub)
      type(sph_config_t), intent(in) :: cfg
      real(dp), intent(in) :: x(3), dt
      real(dp) :: ratio
      ratio = dt/orbital_timestep(cfg%timestep%eta_orbit, cfg%st%radius(x))
      n_sub = max_hole_substeps
      if (ratio < real(max_hole_substeps, dp)) n_sub = max(1, ceiling(ratio))
   end function hole_substep_count

   !> closing half kick at the end of particle k's step, then its next level; .false. when
   !! the state is not finite and the particle is neither retried nor captured.
   !! A step that fails (implicit kick not converged, or ending outside the light cone or
   !! non-finite) is redone from its start on finer levels (retry_step); one that fails on
   !! every level is a capture only for a plunging particle inside capture_factor r_acc
   !! (plunging_orbit), which then keeps its last valid state and is flagged for removal
   !! (docs/decisions/accretion-path.md). events: the counts of this close (event_*)
   logical function close_step(cfg, parts, k, tick, tick_dt, n_eval, events) result(ok)
      type(sph_config_t), intent(in) :: cfg
      type(particles_t), intent(inout) :: parts
      integer, intent(in) :: k
      integer(i8), intent(in) :: tick
      real(dp), intent(in) :: tick_dt
      integer, intent(out) :: n_eval   !< acceleration (metric) evaluations of the kick
      integer, intent(out) :: events(n_events)
      real(dp) :: dt, lorentz_old, force(0:3), v_new(3), a_new(3), lorentz_new, dln_lorentz
      real(dp) :: x_new(3), u_new
      integer :: wanted, finer
      logical :: converged

      dt = real(step_ticks(parts%level(k), cfg%timestep%max_level), dp)*tick_dt
      lorentz_old = parts%lorentz(k)
      x_new = parts%pos(:, k)
      n_eval = 0
      events = 0
      finer = 0
      if (cfg%has_bh) then
         call force_covector(cfg, parts, k, force)
         if (split_steps(cfg) .and. parts%vflow(1, k) < not_split) then
            ! the force's closing half kick after the hole's flow
            call implicit_kick(cfg%st, parts%pos(:, k), parts%vflow(:, k), parts%vflow(:, k), cfg%relativistic, &
                               force, 0.5_dp*dt, cfg%integrator%kick_tolerance, v_new, a_new, lorentz_new, &
                               converged, n_eval, force_part=.true.)
         else
            ! guess: the closing half kick with the acceleration of the step's start, which the
            ! opening kick put into vhalf - vel
            call implicit_kick(cfg%st, parts%pos(:, k), parts%vhalf(:, k), &
                               2.0_dp*parts%vhalf(:, k) - parts%vel(:, k), cfg%relativistic, force, 0.5_dp*dt, &
                               cfg%integrator%kick_tolerance, v_new, a_new, lorentz_new, converged, n_eval)
         end if
         if (converged) converged = finite_state(cfg, parts, k, x_new, v_new, lorentz_old, lorentz_new, dt)
         if (.not. converged) then
            if (lorentz_new > 0.0_dp .and. all(abs(v_new) <= huge(1.0_dp))) then
               events(event_kick_failure) = 1
            else
               events(event_light_cone) = 1
            end if
            call retry_step(cfg, parts, k, force, dt, x_new, v_new, a_new, lorentz_new, finer, n_eval)
            if (finer > 0) then
               events(event_retry) = 1
            else
               ! every finer level failed too: the last valid state stays (never Gamma = 0)
               ok = .false.
               if (all(abs(parts%pos(:, k)) <= huge(1.0_dp))) then
                  if (cfg%st%radius(parts%pos(:, k)) < capture_factor*cfg%r_acc) &
                     ok = plunging_orbit(cfg%st, parts%pos(:, k), parts%vhalf(:, k))
               end if
               if (ok) then
                  parts%remove(k) = .true.
                  events(event_capture) = 1
               end if
               return
            end if
         end if
      else
         a_new = force_acceleration(cfg, parts, k)
         v_new = (parts%vhalf(:, k) + 0.5_dp*dt*a_new)/(1.0_dp + 0.5_dp*dt*cfg%damping)
         a_new = a_new - cfg%damping*v_new
         lorentz_new = 1.0_dp
      end if
      parts%pos(:, k) = x_new
      parts%vel(:, k) = v_new
      parts%acc(:, k) = a_new
      parts%lorentz(k) = lorentz_new
      if (cfg%relativistic) then
         parts%dudt(k) = parts%dudt(k)*lorentz_new
         ! u (Gamma_old/Gamma_new)^(gamma - 1) with the one logarithm that dln Gamma/dt needs
         dln_lorentz = log(lorentz_new/lorentz_old)
         u_new = max(parts%uhalf(k) + 0.5_dp*dt*parts%dudt(k), 0.0_dp)*exp(-(cfg%gamma - 1.0_dp)*dln_lorentz)
         parts%dlnlorentz_dt(k) = dln_lorentz/dt
      else
         u_new = max(parts%uhalf(k) + 0.5_dp*dt*parts%dudt(k), 0.0_dp)
      end if
      ! isentropic (relax): u keeps the value evaluate_forces gave it from the density
      if (cfg%isentropic_k > 0.0_dp) then
         parts%dudt(k) = 0.0_dp
      else
         parts%u(k) = u_new
      end if
      call viscosity_update(cfg, parts, k, dt)

      ok = all(abs(parts%vel(:, k)) <= huge(1.0_dp)) .and. all(abs(parts%pos(:, k)) <= huge(1.0_dp)) &
           .and. abs(parts%u(k)) <= huge(1.0_dp) .and. lorentz_new > 0.0_dp
      if (.not. ok) return

      if (cfg%has_bh) then
         if (cfg%st%radius(parts%pos(:, k)) < cfg%r_acc) then
            parts%remove(k) = .true.
            return
         end if
      end if
      ! the next level: shorten at once, lengthen by one level where aligned; after a retry
      ! at least the level that succeeded
      wanted = level_for_dt(real(ticks_per_sync(cfg%timestep%max_level), dp)*tick_dt, wanted_dt(cfg, parts, k), cfg%timestep%max_level)
      if (finer > 0) wanted = max(wanted, parts%level(k) + finer)
      wanted = min(wanted, cfg%timestep%max_level)
      if (wanted > parts%level(k)) then
         parts%level(k) = wanted
      else if (wanted < parts%level(k)) then
         parts%level(k) = coarsest_allowed_level(tick, max(wanted, parts%level(k) - 1), parts%level(k), cfg%timestep%max_level)
      end if
   end function close_step

   !> whether the closing state of particle k (position x, velocity v, Gamma from lorentz_old
   !! to lorentz_new over a step dt) is finite and inside the light cone, with the energy it
   !! would store; nothing is stored
   logical function finite_state(cfg, parts, k, x, v, lorentz_old, lorentz_new, dt) result(ok)
      type(sph_config_t), intent(in) :: cfg
      type(particles_t), intent(in) :: parts
      integer, intent(in) :: k
      real(dp), intent(in) :: x(3), v(3), lorentz_old, lorentz_new, dt
      real(dp) :: u
      ok = all(abs(v) <= huge(1.0_dp)) .and. all(abs(x) <= huge(1.0_dp)) .and. lorentz_new > 0.0_dp &
           .and. lorentz_new <= huge(1.0_dp)
      if (.not. ok) return
      u = parts%uhalf(k) + 0.5_dp*dt*parts%dudt(k)*merge(lorentz_new, 1.0_dp, cfg%relativistic)
      if (cfg%relativistic) u = u*exp(-(cfg%gamma - 1.0_dp)*log(lorentz_new/lorentz_old))
      ok = abs(u) <= huge(1.0_dp)
   end function finite_state

   !> particle k's step of length dt redone from its start (x0 = x - dt vhalf, vel, acc) as
   !! 2^m steps of the geodesic KDK with the force covector held fixed, m = 1, 2, ... up to
   !! max_level; finer = m of the first that succeeds (0: none), with its end state
   subroutine retry_step(cfg, parts, k, force, dt, x_new, v_new, a_new, lorentz_new, finer, n_eval)
      type(sph_config_t), intent(in) :: cfg
      type(particles_t), intent(in) :: parts
      integer, intent(in) :: k
      real(dp), intent(in) :: force(0:3), dt
      real(dp), intent(out) :: x_new(3), v_new(3), a_new(3), lorentz_new
      integer, intent(out) :: finer
      integer, intent(inout) :: n_eval
      integer :: m, j
      logical :: ok
      finer = 0
      do m = 1, cfg%timestep%max_level - parts%level(k)
         x_new = parts%pos(:, k) - dt*parts%vhalf(:, k)
         v_new = parts%vel(:, k)
         a_new = parts%acc(:, k)
         lorentz_new = parts%lorentz(k)
         ok = .true.
         do j = 1, 2**m
            call kdk_step(cfg%st, x_new, v_new, a_new, lorentz_new, force, dt/real(2**m, dp), &
                          cfg%integrator%kick_tolerance, ok, n_eval)
            if (.not. ok) exit
         end do
         if (ok) ok = finite_state(cfg, parts, k, x_new, v_new, parts%lorentz(k), lorentz_new, dt)
         if (ok) then
            finer = m
            return
         end if
      end do
   end subroutine retry_step

   !> a plunging orbit: moving inwards, with R(r) > 0 (eq. A.12, orbits.f90) from the
   !! particle's r down to the horizon for its own (E, l_z, Q), i.e. no radial turning
   !! point outside the horizon (tested on plunge_samples radii, geometric in r - r+)
   logical function plunging_orbit(st, x, v) result(plunging)
      class(spacetime_t), intent(in) :: st
      real(dp), intent(in) :: x(3), v(3)
      real(dp) :: energy, lz, carter, r, r_plus, s
      integer :: ierr, j
      ! a Newtonian point mass has no turning-point test here: its failed steps near r_acc
      ! are captures as before
      plunging = .not. st%relativistic()
      if (plunging) return
      if (.not. (st%radial_velocity(x, v) < 0.0_dp)) return
      call st%constants_of_motion(x, v, energy, lz, carter, ierr)
      if (ierr /= 0) return
      r = st%radius(x)
      r_plus = st%horizon()
      if (.not. (r > r_plus)) return
      do j = 0, plunge_samples
         s = real(j, dp)/real(plunge_samples, dp)
         ! from r (s = 0) to r+ (1 + 1e-6 of r - r+ above it) on a geometric grid
         if (.not. (radial_function(st%spin, energy, lz, carter, &
                                    r_plus + (r - r_plus)*plunge_closest**s) > 0.0_dp)) return
      end do
      plunging = .true.
   end function plunging_orbit

   !> alpha of particle k at the end of its step of length dt (hydro.f90): Cullen & Dehnen
   !! with d(div v)/dt as the backward difference of div v over the step, or the Morris &
   !! Monaghan rate integrated explicitly
   subroutine viscosity_update(cfg, parts, k, dt)
      type(sph_config_t), intent(in) :: cfg
      type(particles_t), intent(inout) :: parts
      integer, intent(in) :: k
      real(dp), intent(in) :: dt
      real(dp) :: rate(1), alpha(1), divv(1)
      logical :: act(1)
      ! alpha, div v and |curl v| are stored in single precision (kinds.f90 sp)
      alpha(1) = real(parts%alpha(k), dp)
      divv(1) = real(parts%divv(k), dp)
      if (cfg%hydro%viscosity_switch == viscosity_cullen_dehnen) then
         alpha(1) = cullen_dehnen_alpha(alpha(1), dt, parts%h(k), parts%u(k), divv(1), real(parts%curlv(k), dp), &
                                        (divv(1) - real(parts%divv_start(k), dp))/dt, cfg%gamma, &
                                        cfg%hydro%alpha_min, viscosity_alpha_max(viscosity_cullen_dehnen), &
                                        alpha_decay_default)
      else
         act = .true.
         rate = 0.0_dp
         call viscosity_switch_rate(1, parts%h(k:k), parts%u(k:k), divv, alpha, cfg%gamma, &
                                    cfg%hydro%alpha_min, alpha_max_default, alpha_decay_default, act, rate)
         alpha(1) = min(max(alpha(1) + dt*rate(1), cfg%hydro%alpha_min), alpha_max_default)
      end if
      parts%alpha(k) = real(alpha(1), sp)
   end subroutine viscosity_update

   !> F_lam = (d_lam P / rho + d_lam Phi) / omega from the SPH forces (see the header)
   subroutine force_covector(cfg, parts, k, force)
      type(sph_config_t), intent(in) :: cfg
      type(particles_t), intent(in) :: parts
      integer, intent(in) :: k
      real(dp), intent(out) :: force(0:3)
      real(dp) :: lorentz, omega_enthalpy, u, dpdt_over_rho, dphidt
      real(dp) :: v(3)
      if (.not. cfg%relativistic) then
         force(0) = 0.0_dp
         force(1:3) = -force_acceleration(cfg, parts, k)
         return
      end if
      lorentz = parts%lorentz(k)
      u = parts%u(k)   ! predicted to the current time (mid-step u)
      v = parts%vpred(:, k)
      omega_enthalpy = 1.0_dp + cfg%gamma*u
      dpdt_over_rho = (cfg%gamma - 1.0_dp)*(lorentz*parts%dudt(k) - u*parts%divv(k) &
                                            - cfg%gamma*u*parts%dlnlorentz_dt(k)) &
                      + lorentz*dot_product(v, parts%acc_sph(:, k))
      dphidt = parts%dpot_dt(k) + dot_product(v, parts%acc_grav(:, k))
      force(0) = (dpdt_over_rho + dphidt)/omega_enthalpy
      force(1:3) = -(lorentz*parts%acc_sph(:, k) + parts%acc_grav(:, k))/omega_enthalpy
   end subroutine force_covector

   !> total acceleration of particle k at velocity v with its current SPH forces
   subroutine total_acceleration(cfg, parts, k, v, acc, lorentz)
      type(sph_config_t), intent(in) :: cfg
      type(particles_t), intent(in) :: parts
      integer, intent(in) :: k
      real(dp), intent(in) :: v(3)
      real(dp), intent(out) :: acc(3), lorentz
      real(dp) :: force(0:3)
      if (cfg%has_bh) then
         call force_covector(cfg, parts, k, force)
         call cfg%st%acceleration(parts%pos(:, k), v, force, acc, lorentz)
      else
         acc = force_acceleration(cfg, parts, k) - cfg%damping*v
         lorentz = 1.0_dp
      end if
   end subroutine total_acceleration

   !> the acceleration of particle k's forces, SPH (pressure, viscosity) and self-gravity:
   !! stored as its two parts in relativistic scenes (the force covector weighs them
   !! differently), as their sum elsewhere (particles.f90 acc_force)
   pure function force_acceleration(cfg, parts, k) result(acc)
      type(sph_config_t), intent(in) :: cfg
      type(particles_t), intent(in) :: parts
      integer, intent(in) :: k
      real(dp) :: acc(3)
      if (cfg%relativistic) then
         acc = parts%acc_sph(:, k) + parts%acc_grav(:, k)
      else
         acc = parts%acc_force(:, k)
      end if
   end function force_acceleration

   !> the step particle k asks for (Courant, force, orbital, light cone, damping)
   pure function wanted_dt(cfg, parts, k) result(dt)
      type(sph_config_t), intent(in) :: cfg
      type(particles_t), intent(in) :: parts
      integer, intent(in) :: k
      real(dp) :: dt, amag
      dt = huge(1.0_dp)
      if (parts%vsig(k) > 0.0_dp) dt = cfg%timestep%courant*parts%h(k)/parts%vsig(k)
      ! the force criterion takes the star's own forces (pressure, viscosity, self-gravity):
      ! the hole's pull is nearly uniform over a kernel and is resolved by the orbital
      ! criterion below, as Phantom's external forces (docs/decisions/timestep-criteria.md)
      if (cfg%has_bh) then
         amag = norm2(force_acceleration(cfg, parts, k))
      else
         amag = norm2(parts%acc(:, k))
      end if
      if (amag > 0.0_dp) dt = min(dt, cfg%timestep%eta_force*sqrt(parts%h(k)/amag))
      ! the Kerr radial coordinate r, not |x| (|x|^2 = r^2 + a^2 sin^2 theta), as the geodesic scene
      if (cfg%has_bh) dt = min(dt, orbital_timestep(cfg%timestep%eta_orbit, cfg%st%radius(parts%pos(:, k))))
      if (cfg%relativistic .and. parts%lorentz(k) > light_cone_lorentz) &
         dt = min(dt, cfg%st%light_cone_timestep(parts%pos(:, k), parts%vel(:, k), &
                                          parts%acc(:, k), light_cone_fraction))
      if (cfg%damping > 0.0_dp) dt = min(dt, 0.5_dp/cfg%damping)
   end function wanted_dt

   !> Gamma of every particle at its current state (Newtonian and no-BH: 1)
   subroutine lorentz_all(cfg, parts)
      type(sph_config_t), intent(in) :: cfg
      type(particles_t), intent(inout) :: parts
      integer :: k
      real(dp) :: force(0:3), acc(3)
      if (.not. cfg%relativistic) then
         parts%lorentz(1:parts%n) = 1.0_dp
         return
      end if
      force = 0.0_dp
      !$omp parallel do schedule(static) private(acc)
      do k = 1, parts%n
         call cfg%st%acceleration(parts%pos(:, k), parts%vel(:, k), force, acc, parts%lorentz(k))
      end do
      !$omp end parallel do
   end subroutine lorentz_all

   !> density, hydro and gravity of the active particles at the current positions
   !! (tick_dt > 0: also dPhi/dt over each active particle's step; 0 at the start).
   !! Public for the throughput benchmark (bind_sph.f90 sph_step_eval), which times it.
   subroutine evaluate_forces(cfg, parts, t, timer, rebuild, tick_dt, ierr, msg)
      type(sph_config_t), intent(in) :: cfg
      type(particles_t), intent(inout) :: parts
      type(tree_t), intent(inout) :: t
      type(timing_t), intent(inout) :: timer
      logical, intent(in) :: rebuild
      real(dp), intent(in) :: tick_dt
      integer, intent(out) :: ierr
      character(len=*), intent(out) :: msg
      integer :: n, nfail, k
      integer, allocatable :: order(:)
      n = parts%n
      msg = ''
      call timer_start(timer, part_tree)
      ierr = 0
      if (rebuild .or. tree_size(t) /= n) then
         ! the particle arrays follow the new tree order (tree.f90)
         call tree_build(t, n, parts%pos(:, 1:n), ierr)
         if (ierr == 0) then
            call tree_take_order(t, order)
            call particles_permute(parts, order)
            deallocate (order)
         end if
      end if
      if (ierr == 0) call tree_refresh(t, n, parts%pos(:, 1:n), parts%mass(1:n), parts%h(1:n))
      call timer_stop(timer, part_tree)
      if (ierr /= 0) then
         msg = 'tree build failed'
         return
      end if

      call timer_start(timer, part_density)
      parts%divv_start(1:n) = parts%divv(1:n)
      call density_solve(t, n, parts%pos(:, 1:n), parts%mass(1:n), parts%vpred(:, 1:n), parts%active(1:n), &
                         eta_default, density_tol_default, &
                         parts%h(1:n), parts%density_sph(1:n), parts%omega(1:n), parts%divv(1:n), &
                         parts%curlv(1:n), parts%zeta(1:n), ierr, nfail)
      call timer_stop(timer, part_density)
      if (ierr == density_err_unconverged) then
         ierr = 0   ! those particles keep their last iterate; reported in the log by count
      else if (ierr /= 0) then
         msg = 'density solve: invalid input'
         return
      end if

      call timer_start(timer, part_gravity)
      if (cfg%gravity%self_gravity) then
         ! old Phi of the active particles, for d Phi/dt (relativistic scenes)
         if (cfg%relativistic) parts%dpot_dt(1:n) = merge(parts%pot(1:n), parts%dpot_dt(1:n), parts%active(1:n))
         ! near pairs as point masses: hydro_forces below completes their softening
         ! (gravity.f90, docs/decisions/gravity-softening-in-hydro.md); scenes that are not
         ! relativistic keep SPH and self-gravity as one sum (acc_force)
         if (cfg%relativistic) then
            call gravity_tree(t, n, parts%pos(:, 1:n), parts%mass(1:n), parts%h(1:n), parts%active(1:n), &
                              cfg%gravity%theta_open, parts%acc_grav(:, 1:n), parts%pot(1:n), ierr, &
                              near_newtonian=.true.)
         else
            call gravity_tree(t, n, parts%pos(:, 1:n), parts%mass(1:n), parts%h(1:n), parts%active(1:n), &
                              cfg%gravity%theta_open, parts%acc_force(:, 1:n), parts%pot(1:n), ierr, &
                              near_newtonian=.true.)
         end if
         if (ierr /= 0) then
            msg = 'gravity: invalid input'
            return
         end if
      else if (cfg%relativistic) then
         parts%acc_grav(:, 1:n) = 0.0_dp
      else
         ! hydro adds to the active particles' sums; the others keep theirs
         !$omp parallel do schedule(static)
         do k = 1, n
            if (parts%active(k)) parts%acc_force(:, k) = 0.0_dp
         end do
         !$omp end parallel do
      end if
      call timer_stop(timer, part_gravity)

      if (cfg%isentropic_k > 0.0_dp) then
         !$omp parallel do schedule(static)
         do k = 1, n
            if (parts%active(k)) parts%u(k) = cfg%isentropic_k*parts%density_sph(k)**(cfg%gamma - 1.0_dp) &
                                                  /(cfg%gamma - 1.0_dp)
         end do
         !$omp end parallel do
      end if

      call timer_start(timer, part_hydro)
      !$omp parallel do schedule(static)
      do k = 1, n
         if (parts%active(k) .or. tick_dt == 0.0_dp) parts%density_pred(k) = parts%density_sph(k)
      end do
      !$omp end parallel do
      ! the Balsara factor is formed in hydro from div v and |curl v| (not stored); the SPH
      ! sums use D, so the pressure takes u / Gamma (P = (gamma - 1) rho u, rho = D /
      ! Gamma), the sound speed u; with self-gravity, the softening of the near pairs and
      ! the softening-gradient term are added to the gravity and the potential
      if (cfg%relativistic .and. cfg%gravity%self_gravity) then
         call hydro_forces(t, n, parts%pos(:, 1:n), parts%mass(1:n), parts%h(1:n), parts%vpred(:, 1:n), &
                           parts%density_pred(1:n), parts%u(1:n), parts%omega(1:n), parts%alpha(1:n), &
                           active=parts%active(1:n), gamma=cfg%gamma, &
                           acc_sph=parts%acc_sph(:, 1:n), dudt=parts%dudt(1:n), vsig=parts%vsig(1:n), ierr=ierr, &
                           zeta=parts%zeta(1:n), acc_gravity_gradh=parts%acc_grav(:, 1:n), &
                           lorentz=parts%lorentz(1:n), pot_gravity=parts%pot(1:n), &
                           divv=parts%divv(1:n), curlv=parts%curlv(1:n))
      else if (cfg%relativistic) then
         call hydro_forces(t, n, parts%pos(:, 1:n), parts%mass(1:n), parts%h(1:n), parts%vpred(:, 1:n), &
                           parts%density_pred(1:n), parts%u(1:n), parts%omega(1:n), parts%alpha(1:n), &
                           active=parts%active(1:n), gamma=cfg%gamma, &
                           acc_sph=parts%acc_sph(:, 1:n), dudt=parts%dudt(1:n), vsig=parts%vsig(1:n), ierr=ierr, &
                           lorentz=parts%lorentz(1:n), divv=parts%divv(1:n), curlv=parts%curlv(1:n))
      else if (cfg%gravity%self_gravity) then
         call hydro_forces(t, n, parts%pos(:, 1:n), parts%mass(1:n), parts%h(1:n), parts%vpred(:, 1:n), &
                           parts%density_pred(1:n), parts%u(1:n), parts%omega(1:n), parts%alpha(1:n), &
                           active=parts%active(1:n), gamma=cfg%gamma, &
                           acc_sph=parts%acc_force(:, 1:n), dudt=parts%dudt(1:n), vsig=parts%vsig(1:n), ierr=ierr, &
                           zeta=parts%zeta(1:n), lorentz=parts%lorentz(1:n), pot_gravity=parts%pot(1:n), &
                           divv=parts%divv(1:n), curlv=parts%curlv(1:n), summed=.true.)
      else
         call hydro_forces(t, n, parts%pos(:, 1:n), parts%mass(1:n), parts%h(1:n), parts%vpred(:, 1:n), &
                           parts%density_pred(1:n), parts%u(1:n), parts%omega(1:n), parts%alpha(1:n), &
                           active=parts%active(1:n), gamma=cfg%gamma, &
                           acc_sph=parts%acc_force(:, 1:n), dudt=parts%dudt(1:n), vsig=parts%vsig(1:n), ierr=ierr, &
                           lorentz=parts%lorentz(1:n), divv=parts%divv(1:n), curlv=parts%curlv(1:n), summed=.true.)
      end if
      call timer_stop(timer, part_hydro)
      if (ierr /= 0) then
         msg = 'hydro forces: invalid input'
         return
      end if

      if (cfg%gravity%self_gravity .and. cfg%relativistic) then
         ! d Phi/dt from the complete potential (dpot_dt holds the old Phi of active particles)
         if (tick_dt == 0.0_dp) then
            where (parts%active(1:n)) parts%dpot_dt(1:n) = 0.0_dp
         else
            !$omp parallel do schedule(static)
            do k = 1, n
               if (parts%active(k)) parts%dpot_dt(k) = (parts%pot(k) - parts%dpot_dt(k)) &
                                                       /(real(step_ticks(parts%level(k), cfg%timestep%max_level), dp)*tick_dt)
            end do
            !$omp end parallel do
         end if
      end if
   end subroutine evaluate_forces

   !> Saitoh & Makino (2009): no particle more than limiter_levels coarser than an active
   !! neighbour; a particle in the middle of a long step is woken up (its step shortened,
   !! the opening half kick corrected). Neighbours are found leaf by leaf, as in the
   !! density solve: the leaves near a leaf's active particles are gathered once.
   subroutine limit_neighbour_levels(cfg, parts, t, tick, tick_dt, n_metric)
      type(sph_config_t), intent(in) :: cfg
      type(particles_t), intent(inout) :: parts
      type(tree_t), intent(in) :: t
      integer(i8), intent(in) :: tick
      real(dp), intent(in) :: tick_dt
      integer(i8), intent(inout) :: n_metric   !< acceleration evaluations of redone hole flows
      integer, allocatable :: wake(:), sub(:)
      type(tree_nodes_t) :: leaves
      integer :: k, j, il, jl, js, ns, target_level, new_level, first, last
      integer(i8) :: s_old, s_new, t_start
      real(dp) :: dv(3), x0(3), radius, r2, d(3), lo(3), hi(3), hmax
      allocate (wake(parts%n))
      wake = -1
      !$omp parallel private(leaves, sub, radius, k, target_level, r2, jl, js, ns, j, d, first, last, lo, hi, hmax)
      !$omp do schedule(dynamic, 4)
      do il = 1, tree_leaf_count(t)
         call tree_leaf_info(t, il, first, last, lo, hi, hmax)
         radius = 0.0_dp
         do k = first, last
            if (parts%active(k) .and. parts%level(k) - cfg%timestep%limiter_levels > 0) &
               radius = max(radius, kernel_radius*parts%h(k))
         end do
         if (.not. (radius > 0.0_dp)) cycle
         call tree_walk(t, lo, hi, radius, .false., leaves)
         do k = first, last
            if (.not. parts%active(k)) cycle
            target_level = parts%level(k) - cfg%timestep%limiter_levels
            if (target_level <= 0) cycle
            r2 = (kernel_radius*parts%h(k))**2
            call tree_nodes_near(leaves, parts%pos(:, k), kernel_radius*parts%h(k), .false., sub, ns)
            do js = 1, ns
               jl = sub(js)
               do j = leaves%first(jl), leaves%last(jl)
                  if (parts%level(j) >= target_level) cycle
                  d = parts%pos(:, j) - parts%pos(:, k)
                  if (d(1)*d(1) + d(2)*d(2) + d(3)*d(3) < r2) then
                     !$omp atomic
                     wake(j) = max(wake(j), target_level)
                  end if
               end do
            end do
         end do
      end do
      !$omp end do
      !$omp end parallel
      do j = 1, parts%n
         if (wake(j) < 0 .or. parts%remove(j)) cycle
         if (parts%active(j)) then
            ! it opens its next step now: just take the finer level
            parts%level(j) = max(parts%level(j), wake(j))
            cycle
         end if
         s_old = step_ticks(parts%level(j), cfg%timestep%max_level)
         t_start = step_start(tick, parts%level(j), cfg%timestep%max_level)
         new_level = wake(j)
         do while (new_level > parts%level(j))
            s_new = step_ticks(new_level, cfg%timestep%max_level)
            if (t_start + s_new > tick) exit
            new_level = new_level - 1
         end do
         if (new_level <= parts%level(j)) cycle
         s_new = step_ticks(new_level, cfg%timestep%max_level)
         ! the opening kick was for s_old: redo it for s_new, and the drift done since
         ! t_start with the old half-step velocity
         if (split_steps(cfg)) then
            ! the hole's flow too, from the step's start
            x0 = parts%pos(:, j) - real(tick - t_start, dp)*tick_dt*parts%vhalf(:, j)
            call open_kick(cfg, parts, j, x0, real(s_new, dp)*tick_dt, n_metric)
            parts%pos(:, j) = x0 + real(tick - t_start, dp)*tick_dt*parts%vhalf(:, j)
         else
            dv = -0.5_dp*real(s_old - s_new, dp)*tick_dt*parts%acc(:, j)
            parts%vhalf(:, j) = parts%vhalf(:, j) + dv
            parts%pos(:, j) = parts%pos(:, j) + real(tick - t_start, dp)*tick_dt*dv
         end if
         parts%uhalf(j) = max(parts%uhalf(j) - 0.5_dp*real(s_old - s_new, dp)*tick_dt*parts%dudt(j), 0.0_dp)
         parts%level(j) = new_level
      end do
   end subroutine limit_neighbour_levels

end module sph_evolve
