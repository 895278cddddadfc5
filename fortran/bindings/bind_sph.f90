!> bind_sph: flat f2py entry points over the SPH core (tree, density, gravity, hydro).
!! Arguments are explicit-shape arrays and scalars of iso_c_binding kinds only (see
!! BUILD-NOTES); each call builds its own tree from the arrays given, sorts copies of the
!! particle arrays into tree order (as the engine keeps its own, tree.f90), and returns
!! every result in the caller's particle order. Logical masks arrive as integer arrays
!! (0 = false). sph_step_eval instead runs the engine's own force evaluation
!! (sph_evolve.f90 evaluate_forces) and returns the arrays in tree order, as the engine
!! keeps them, for the throughput benchmark.
module bind_sph
   use iso_c_binding, only: c_double, c_int
   use tree, only: tree_t, tree_build, tree_build_sorted, tree_neighbours, tree_memory_bytes, tree_order
   use omp_lib, only: omp_get_wtime
   use density, only: density_solve
   use gravity, only: gravity_tree, gravity_direct
   use hydro, only: hydro_forces, viscosity_switch_rate, balsara_factor, cullen_dehnen_alpha
   use particle_fields, only: particle_field_table, n_particle_fields, field_bytes
   use kinds, only: i8, sp, flag_kind
   use particles, only: particles_t, particles_allocate, particles_allocate_sph
   use sph_evolve, only: sph_config_t, evaluate_forces
   use timing, only: timing_t, part_tree, part_density, part_hydro, part_gravity
   use accretion, only: accretion_record_t
   use snapshot, only: snapshot_header_t
   use checkpoint, only: run_state_t, checkpoint_read, checkpoint_write
   use kernel, only: kernel_w, kernel_dwdr, kernel_dwdh, soft_phi, soft_dphidr, soft_dphidh
   implicit none
   private
   public :: sph_density, tree_neighbour_lists, gravity_tree_eval, gravity_direct_eval
   public :: hydro_eval, hydro_lorentz_eval, viscosity_switch_eval, cullen_dehnen_eval, balsara_eval
   public :: kernel_eval, sph_step_eval, sph_step_force_sum
   public :: tree_order_eval, particle_field_count, particle_field_info, checkpoint_copy

contains

   !> density and smoothing length of the active particles; h in: guess (<= 0 to estimate)
   !! ierr: 0, 1 bad input, 2 some particles unconverged (nfail), 3 bad positions
   subroutine sph_density(n, pos, vel, mass, active, eta, tol, h, rho, omega, divv, curlv, &
                          zeta, nfail, ierr)
      integer(c_int), intent(in) :: n
      real(c_double), intent(in) :: pos(3, n), vel(3, n), mass(n), eta, tol
      integer(c_int), intent(in) :: active(n)
      real(c_double), intent(inout) :: h(n)
      real(c_double), intent(out) :: rho(n), omega(n), divv(n), curlv(n), zeta(n)
      integer(c_int), intent(out) :: nfail, ierr
      type(tree_t) :: t
      integer, allocatable :: ord(:)
      real(c_double), allocatable :: ps(:, :), ms(:), hs(:), vs(:, :), rhos(:)
      real(sp), allocatable :: out(:, :)   ! omega, divv, curlv, zeta: stored in single precision
      logical(flag_kind), allocatable :: acts(:)
      integer :: e, nf
      zeta = 0.0_c_double
      rho = 0.0_c_double
      omega = 0.0_c_double
      divv = 0.0_c_double
      curlv = 0.0_c_double
      nfail = 0
      allocate (ps, source=pos)
      allocate (ms, source=mass)
      hs = max(h, 0.0_c_double)
      call tree_build_sorted(t, n, ps, ms, hs, e)
      if (e /= 0) then
         ierr = 1 + 2*(e/2)
         return
      end if
      ord = tree_order(t)
      vs = vel(:, ord)
      acts = logical(active(ord) /= 0, flag_kind)
      allocate (out(n, 4), source=0.0_sp)
      allocate (rhos(n), source=0.0_c_double)
      call density_solve(t, n, ps, ms, vs, acts, eta, tol, hs, rhos, out(:, 1), out(:, 2), out(:, 3), &
                         out(:, 4), e, nf)
      ! back to the caller's order; inactive particles keep h as given and get zeros
      h(ord) = merge(hs, h(ord), acts)
      rho(ord) = rhos
      omega(ord) = real(out(:, 1), c_double)
      divv(ord) = real(out(:, 2), c_double)
      curlv(ord) = real(out(:, 3), c_double)
      zeta(ord) = real(out(:, 4), c_double)
      nfail = nf
      ierr = e
   end subroutine sph_density

   !> for each of the m points x(:,j), the caller indices (1-based) of the particles with
   !! |pos - x|^2 < radius(j)^2 in lists(1:counts(j), j); ierr = 1 if some point had more
   !! than nmax (counts then holds the true count), 3 on bad positions
   subroutine tree_neighbour_lists(n, pos, m, x, radius, nmax, counts, lists, ierr)
      integer(c_int), intent(in) :: n, m, nmax
      real(c_double), intent(in) :: pos(3, n), x(3, m), radius(m)
      integer(c_int), intent(out) :: counts(m), lists(nmax, m), ierr
      type(tree_t) :: t
      integer, allocatable :: ord(:)
      real(c_double), allocatable :: ps(:, :), ms(:), hs(:)
      integer :: j, e, nf, emax
      lists = 0
      counts = 0
      allocate (ps, source=pos)
      allocate (ms(n), hs(n), source=0.0_c_double)
      ms = 1.0_c_double
      call tree_build_sorted(t, n, ps, ms, hs, e)
      if (e /= 0) then
         ierr = 3
         return
      end if
      ord = tree_order(t)
      emax = 0
      !$omp parallel do schedule(dynamic, 16) private(e, nf) reduction(max:emax)
      do j = 1, m
         call tree_neighbours(t, ps, x(:, j), radius(j), nmax, lists(:, j), nf, e)
         counts(j) = nf
         ! tree slots to the caller's indices
         lists(1:min(nf, nmax), j) = ord(lists(1:min(nf, nmax), j))
         emax = max(emax, e)
      end do
      !$omp end parallel do
      ierr = emax
   end subroutine tree_neighbour_lists

   !> tree gravity (acc(3,n), pot(n); zeros for inactive particles) with opening theta
   !! ierr: 0, 1 bad input, 3 bad positions
   subroutine gravity_tree_eval(n, pos, mass, h, theta, active, acc, pot, ierr)
      integer(c_int), intent(in) :: n
      real(c_double), intent(in) :: pos(3, n), mass(n), h(n), theta
      integer(c_int), intent(in) :: active(n)
      real(c_double), intent(out) :: acc(3, n), pot(n)
      integer(c_int), intent(out) :: ierr
      type(tree_t) :: t
      integer, allocatable :: ord(:)
      real(c_double), allocatable :: ps(:, :), ms(:), hs(:), accs(:, :), pots(:)
      integer :: e
      acc = 0.0_c_double
      pot = 0.0_c_double
      allocate (ps, source=pos)
      allocate (ms, source=mass)
      allocate (hs, source=h)
      call tree_build_sorted(t, n, ps, ms, hs, e)
      if (e /= 0) then
         ierr = 1 + 2*(e/2)
         return
      end if
      ord = tree_order(t)
      allocate (accs(3, n), pots(n), source=0.0_c_double)
      call gravity_tree(t, n, ps, ms, hs, logical(active(ord) /= 0, flag_kind), theta, accs, pots, e)
      acc(:, ord) = accs
      pot(ord) = pots
      ierr = e
   end subroutine gravity_tree_eval

   !> direct-summation gravity with the same softening
   subroutine gravity_direct_eval(n, pos, mass, h, acc, pot)
      integer(c_int), intent(in) :: n
      real(c_double), intent(in) :: pos(3, n), mass(n), h(n)
      real(c_double), intent(out) :: acc(3, n), pot(n)
      call gravity_direct(n, pos, mass, h, acc, pot)
   end subroutine gravity_direct_eval

   !> hydro forces of the active particles for given state; builds the tree from pos,
   !! mass, h. ierr: 0, 1 bad input, 3 bad positions
   subroutine hydro_eval(n, pos, vel, mass, h, rho, u, omega, alpha, balsara, zeta, gamma, &
                         active, acc_pressure, acc_visc, acc_gravity_gradh, dudt, vsig, ierr)
      integer(c_int), intent(in) :: n
      real(c_double), intent(in) :: pos(3, n), vel(3, n), mass(n), h(n), rho(n), u(n)
      real(c_double), intent(in) :: omega(n), alpha(n), balsara(n), zeta(n), gamma
      integer(c_int), intent(in) :: active(n)
      real(c_double), intent(out) :: acc_pressure(3, n), acc_visc(3, n), dudt(n), vsig(n)
      real(c_double), intent(out) :: acc_gravity_gradh(3, n)
      integer(c_int), intent(out) :: ierr
      real(c_double), allocatable :: lorentz(:)
      allocate (lorentz(n), source=1.0_c_double)
      call hydro_lorentz_eval(n, pos, vel, mass, h, rho, u, omega, alpha, balsara, zeta, gamma, lorentz, &
                              active, acc_pressure, acc_visc, acc_gravity_gradh, dudt, vsig, ierr)
   end subroutine hydro_eval

   !> hydro_eval with the Lorentz factor Gamma of each particle (rho: the density of the
   !! SPH sums, D = Gamma rho; pressure from u/Gamma, sound speed from u)
   subroutine hydro_lorentz_eval(n, pos, vel, mass, h, rho, u, omega, alpha, balsara, zeta, gamma, &
                                 lorentz, active, acc_pressure, acc_visc, acc_gravity_gradh, dudt, vsig, ierr)
      integer(c_int), intent(in) :: n
      real(c_double), intent(in) :: pos(3, n), vel(3, n), mass(n), h(n), rho(n), u(n)
      real(c_double), intent(in) :: omega(n), alpha(n), balsara(n), zeta(n), gamma, lorentz(n)
      integer(c_int), intent(in) :: active(n)
      real(c_double), intent(out) :: acc_pressure(3, n), acc_visc(3, n), dudt(n), vsig(n)
      real(c_double), intent(out) :: acc_gravity_gradh(3, n)
      integer(c_int), intent(out) :: ierr
      type(tree_t) :: t
      integer, allocatable :: ord(:)
      real(c_double), allocatable :: ps(:, :), ms(:), hs(:), vs(:, :), sc(:, :), ap(:, :), av(:, :), ag(:, :)
      real(c_double), allocatable :: du(:)
      ! omega, alpha, zeta and v_sig are held in single precision (kinds.f90 sp)
      real(sp), allocatable :: aux(:, :), vsg(:)
      integer :: e
      acc_pressure = 0.0_c_double
      acc_visc = 0.0_c_double
      acc_gravity_gradh = 0.0_c_double
      dudt = 0.0_c_double
      vsig = 0.0_c_double
      allocate (ps, source=pos)
      allocate (ms, source=mass)
      allocate (hs, source=h)
      call tree_build_sorted(t, n, ps, ms, hs, e)
      if (e /= 0) then
         ierr = 1 + 2*(e/2)
         return
      end if
      ord = tree_order(t)
      vs = vel(:, ord)
      ! the scalars in tree order: rho, u, balsara, Gamma; omega, alpha, zeta
      sc = reshape([rho(ord), u(ord), balsara(ord), lorentz(ord)], [n, 4])
      aux = reshape(real([omega(ord), alpha(ord), zeta(ord)], sp), [n, 3])
      allocate (ap(3, n), av(3, n), ag(3, n), source=0.0_c_double)
      allocate (du(n), source=0.0_c_double)
      allocate (vsg(n), source=0.0_sp)
      call hydro_forces(t, n, ps, ms, hs, vs, sc(:, 1), sc(:, 2), aux(:, 1), aux(:, 2), sc(:, 3), &
                        logical(active(ord) /= 0, flag_kind), gamma, ap, du, vsg, e, acc_visc=av, &
                        zeta=aux(:, 3), acc_gravity_gradh=ag, lorentz=sc(:, 4))
      acc_pressure(:, ord) = ap
      acc_visc(:, ord) = av
      acc_gravity_gradh(:, ord) = ag
      dudt(ord) = du
      vsig(ord) = real(vsg, c_double)
      ierr = e
   end subroutine hydro_lorentz_eval

   !> d alpha/dt of the viscosity switch (all particles)
   subroutine viscosity_switch_eval(n, h, u, divv, alpha, gamma, alpha_min, alpha_max, ell, &
                                    dalphadt)
      integer(c_int), intent(in) :: n
      real(c_double), intent(in) :: h(n), u(n), divv(n), alpha(n), gamma, alpha_min
      real(c_double), intent(in) :: alpha_max, ell
      real(c_double), intent(out) :: dalphadt(n)
      logical :: act(n)
      act = .true.
      dalphadt = 0.0_c_double
      call viscosity_switch_rate(n, h, u, divv, alpha, gamma, alpha_min, alpha_max, ell, act, &
                                 dalphadt)
   end subroutine viscosity_switch_eval

   !> alpha after one step of length dt(i) of the Cullen & Dehnen switch (all particles)
   subroutine cullen_dehnen_eval(n, alpha_old, dt, h, u, divv, curlv, ddivv_dt, gamma, alpha_min, &
                                 alpha_max, sigma, alpha)
      integer(c_int), intent(in) :: n
      real(c_double), intent(in) :: alpha_old(n), dt(n), h(n), u(n), divv(n), curlv(n), ddivv_dt(n)
      real(c_double), intent(in) :: gamma, alpha_min, alpha_max, sigma
      real(c_double), intent(out) :: alpha(n)
      alpha = cullen_dehnen_alpha(alpha_old, dt, h, u, divv, curlv, ddivv_dt, gamma, alpha_min, alpha_max, sigma)
   end subroutine cullen_dehnen_eval

   !> Balsara limiter factor
   subroutine balsara_eval(n, h, u, divv, curlv, gamma, f)
      integer(c_int), intent(in) :: n
      real(c_double), intent(in) :: h(n), u(n), divv(n), curlv(n), gamma
      real(c_double), intent(out) :: f(n)
      call balsara_factor(n, h, u, divv, curlv, gamma, f)
   end subroutine balsara_eval

   !> kernel and softening values at m (r, h) pairs
   subroutine kernel_eval(m, r, h, w, dwdr, dwdh, phi, dphidr, dphidh)
      integer(c_int), intent(in) :: m
      real(c_double), intent(in) :: r(m), h(m)
      real(c_double), intent(out) :: w(m), dwdr(m), dwdh(m), phi(m), dphidr(m), dphidh(m)
      integer :: j
      do j = 1, m
         w(j) = kernel_w(r(j), h(j))
         dwdr(j) = kernel_dwdr(r(j), h(j))
         dwdh(j) = kernel_dwdh(r(j), h(j))
         phi(j) = soft_phi(r(j), h(j))
         dphidr(j) = soft_dphidr(r(j), h(j))
         dphidh(j) = soft_dphidh(r(j), h(j))
      end do
   end subroutine kernel_eval

   !> One force evaluation of the engine: sph_evolve.f90 evaluate_forces, the routine
   !! every substep of a run calls, with a tree rebuild and every particle active, in a
   !! run without black hole (sph_config_t defaults, Gamma = 1, adiabatic u): tree build
   !! and permutation of every particle field, density and h (h in: guess, <= 0 to
   !! estimate), tree gravity, Balsara factor, hydro forces with the softening-gradient
   !! term added to acc_grav. Like the engine it leaves the particles in tree order:
   !! pos, vel, mass, u, alpha and h come back sorted, order(k) being the index before the
   !! call of the particle now at k, and every output is in that order. acc_sph: pressure
   !! + viscosity. seconds(5): the engine's own timers (timing.f90) for tree, density,
   !! hydro, gravity, and the whole call; tree_bytes: memory held by the tree.
   !! ierr: 0, or 1 when evaluate_forces fails. The particles are stored as a relativistic
   !! scene stores them (particle_fields.f90 need_relativistic: SPH and self-gravity
   !! apart; with Gamma = 1 nothing else differs); sph_step_force_sum is the other layout.
   subroutine sph_step_eval(n, pos, vel, mass, u, alpha, gamma, theta, h, rho, omega, acc_sph, acc_grav, pot, &
                            dudt, vsig, order, seconds, tree_bytes, ierr)
      integer(c_int), intent(in) :: n
      real(c_double), intent(inout) :: pos(3, n), vel(3, n), mass(n), u(n), alpha(n)
      real(c_double), intent(in) :: gamma, theta
      real(c_double), intent(inout) :: h(n)
      real(c_double), intent(out) :: rho(n), omega(n), acc_sph(3, n)
      real(c_double), intent(out) :: acc_grav(3, n), pot(n), dudt(n), vsig(n), seconds(5)
      integer(c_int), intent(out) :: order(n)
      real(c_double), intent(out) :: tree_bytes
      integer(c_int), intent(out) :: ierr
      type(tree_t) :: t
      type(particles_t) :: parts
      type(sph_config_t) :: cfg
      type(timing_t) :: timer
      character(len=256) :: msg
      real(c_double) :: t0
      integer :: e
      seconds = 0.0_c_double
      order = 0
      call step_eval_state(n, pos, vel, mass, u, alpha, gamma, theta, h, .true., cfg, parts)
      t0 = omp_get_wtime()
      call evaluate_forces(cfg, parts, t, timer, .true., 0.0_c_double, e, msg)
      seconds(5) = omp_get_wtime() - t0
      ierr = merge(1, 0, e /= 0)
      seconds(1:4) = timer%seconds([part_tree, part_density, part_hydro, part_gravity])
      tree_bytes = real(tree_memory_bytes(t), c_double)
      ! IDs 1..n follow the particles through the permutation
      order = int(parts%id)
      pos = parts%pos
      vel = parts%vel
      mass = parts%mass
      u = parts%u
      alpha = parts%alpha
      h = parts%h
      rho = parts%density_sph
      omega = parts%omega
      acc_sph = parts%acc_sph
      acc_grav = parts%acc_grav
      pot = parts%pot
      dudt = parts%dudt
      vsig = parts%vsig
   end subroutine sph_step_eval

   !> sph_step_eval's evaluation with the particles stored as a scene that is not
   !! relativistic stores them: SPH and self-gravity as one sum, acc_force, which is
   !! returned with order (as sph_step_eval's); ierr as there
   subroutine sph_step_force_sum(n, pos, vel, mass, u, alpha, gamma, theta, h, acc_force, order, ierr)
      integer(c_int), intent(in) :: n
      real(c_double), intent(in) :: pos(3, n), vel(3, n), mass(n), u(n), alpha(n), gamma, theta, h(n)
      real(c_double), intent(out) :: acc_force(3, n)
      integer(c_int), intent(out) :: order(n), ierr
      type(tree_t) :: t
      type(particles_t) :: parts
      type(sph_config_t) :: cfg
      type(timing_t) :: timer
      character(len=256) :: msg
      integer :: e
      acc_force = 0.0_c_double
      order = 0
      call step_eval_state(n, pos, vel, mass, u, alpha, gamma, theta, h, .false., cfg, parts)
      call evaluate_forces(cfg, parts, t, timer, .true., 0.0_c_double, e, msg)
      ierr = merge(1, 0, e /= 0)
      order = int(parts%id)
      acc_force = parts%acc_force
   end subroutine sph_step_force_sum

   !> the configuration (no black hole, Gamma = 1; relativistic: the layout that stores SPH
   !! and self-gravity apart) and the particles, every one active, of the state
   !! sph_initialise gives evaluate_forces, for sph_step_eval and sph_step_force_sum
   subroutine step_eval_state(n, pos, vel, mass, u, alpha, gamma, theta, h, relativistic, cfg, parts)
      integer(c_int), intent(in) :: n
      real(c_double), intent(in) :: pos(3, n), vel(3, n), mass(n), u(n), alpha(n), gamma, theta, h(n)
      logical, intent(in) :: relativistic
      type(sph_config_t), intent(out) :: cfg
      type(particles_t), intent(out) :: parts
      integer :: k
      cfg%gamma = gamma
      cfg%gravity%theta_open = theta
      cfg%relativistic = relativistic
      call particles_allocate(parts, n)
      call particles_allocate_sph(parts, split_steps=.false., relativistic=relativistic)
      parts%pos = pos
      parts%vel = vel
      parts%mass = mass
      parts%u = u
      parts%alpha = real(alpha, sp)
      parts%h = max(h, 0.0_c_double)
      parts%id = [(int(k, i8), k=1, n)]
      parts%vpred = vel
      parts%active = .true.
   end subroutine step_eval_state

   !> the tree's particle order: order(k) = caller index (1-based) of tree slot k.
   !! Permuting the caller's arrays by it makes their accesses in the walks sequential.
   subroutine tree_order_eval(n, pos, order, ierr)
      integer(c_int), intent(in) :: n
      real(c_double), intent(in) :: pos(3, n)
      integer(c_int), intent(out) :: order(n), ierr
      type(tree_t) :: t
      integer :: e
      order = 0
      call tree_build(t, n, pos, e)
      ierr = e
      if (e == 0) order = tree_order(t)
   end subroutine tree_order_eval

   !> number of rows of the particle field table (particle_fields.f90)
   subroutine particle_field_count(count)
      integer(c_int), intent(out) :: count
      count = n_particle_fields
   end subroutine particle_field_count

   !> row f (1-based) of the particle field table: component name, dataset name ('' if
   !! never written), units, description, storage (1 real, 2 real (3,n), 3 int64, 6 real32,
   !! 4 int32, 5 logical), family (1 every scene, 2 SPH), output (0 none, 1 snapshot,
   !! 2 snapshot with gas, 3 checkpoint), bytes per particle in memory in an SPH scene
   !! (0 for a field it derives, particle_fields.f90 sph_derived), need (the SPH scenes
   !! that store it: 0 all, 1 split steps, 2 relativistic, 3 not relativistic); ierr = 1
   !! when f is out of range
   subroutine particle_field_info(f, name, dataset, units, description, storage, family, output, bytes, need, ierr)
      integer(c_int), intent(in) :: f
      character(len=16), intent(out) :: name
      character(len=24), intent(out) :: dataset
      character(len=48), intent(out) :: units
      character(len=96), intent(out) :: description
      integer(c_int), intent(out) :: storage, family, output, bytes, need, ierr
      name = ''
      dataset = ''
      units = ''
      description = ''
      storage = 0
      family = 0
      output = 0
      bytes = 0
      need = 0
      ierr = 1
      if (f < 1 .or. f > n_particle_fields) return
      ierr = 0
      name = particle_field_table(f)%name
      dataset = particle_field_table(f)%dataset
      units = particle_field_table(f)%units
      description = particle_field_table(f)%description
      storage = particle_field_table(f)%storage
      family = particle_field_table(f)%family
      output = particle_field_table(f)%output
      bytes = merge(0, field_bytes(f), particle_field_table(f)%sph_derived)
      need = particle_field_table(f)%need
   end subroutine particle_field_info

   !> read the latest checkpoint of directory src (checkpoint_read) and write it again
   !! to directory dst (checkpoint_write, a default header): the particle fields of the
   !! two files must agree (tests/test_particle_fields.py). ierr: 0, or that of the
   !! failing call
   subroutine checkpoint_copy(src, dst, ierr)
      character(len=*), intent(in) :: src, dst
      integer(c_int), intent(out) :: ierr
      type(particles_t) :: parts
      type(accretion_record_t) :: record
      type(run_state_t) :: state
      type(snapshot_header_t) :: header
      character(len=1024) :: msg
      character(len=:), allocatable :: options_text
      integer :: e
      integer, parameter :: keep_all = huge(1)
      call checkpoint_read(src, '', parts, record, state, options_text, e, msg, layout_from_file=.true.)
      if (e == 0) call checkpoint_write(dst, header, parts, record, state, options_text, keep_all, e, msg)
      ierr = e
   end subroutine checkpoint_copy

end module bind_sph
