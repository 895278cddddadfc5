!> run_loop: the one run loop every scene shares. A scene (an extension of scene_t)
!! supplies its state and its advance across one synchronisation interval; this module
!! owns the rest, once:
!!   - the timeline: synchronisation points at t_offset + j dt_output / rows_per_output,
!!     outputs at t_offset + k dt_output (exact multiples, never accumulated, so that a
!!     restarted run meets the same times bit for bit), t_end;
!!   - outputs (snap_NNNN.h5), the evolution log (evolution.csv, a row per
!!     synchronisation point), the accretion record (accreted.h5);
!!   - checkpoints (every dt_checkpoint, at the end, on a stop request and on SIGTERM or
!!     SIGINT) and the restart from the newest one;
!!   - progress lines, timing.json, and the state of a failed interval (snap_failed.h5).
!! Files list the particles by ParticleID (scenes may hold them in another order).
module run_loop
   use kinds, only: dp, i8
   use params, only: params_t, params_write, params_record, params_compare, params_restartable_keys, record_len
   use version, only: code_version, code_source
   use particles, only: particles_t, particles_sort_by_id
   use spacetime, only: spacetime_t
   use accretion, only: accretion_record_t, accretion_collect, accretion_append, inside_accretion_radius
   use snapshot, only: snapshot_header_t, snapshot_write, snapshot_name, accreted_write
   use checkpoint, only: run_state_t, checkpoint_write, checkpoint_read
   use evolution_log, only: core_ids_choose, evolution_open, evolution_row, evolution_truncate
   use timing
   use file_utils, only: rename_file
   use signals, only: signal_received
   implicit none
   private

   !> ierr of a failed interval (the state is written to snap_failed.h5)
   integer, parameter, public :: run_failed = 3
   !> relative slack in comparisons of synchronisation times
   real(dp), parameter :: time_slack = 1.0e-12_dp, end_slack = 1.0e-14_dp, index_slack = 1.0e-6_dp

   !> what a scene provides to the run loop
   type, abstract, public :: scene_t
      type(snapshot_header_t) :: header
      real(dp) :: t_unit_code = 1.0_dp    !< one namelist time unit in code units
      real(dp) :: t_offset = 0.0_dp       !< code time of namelist time 0 (tde: pericentre)
      logical :: has_bh = .false.         !< particles can be accreted by st
      real(dp) :: r_acc = 0.0_dp          !< accretion radius (with has_bh)
      class(spacetime_t), allocatable :: st
      !> particles the scene removed inside an interval (times since its start), moved into
      !! the accretion record after each interval
      type(accretion_record_t) :: departed
   contains
      procedure(prepare_interface), deferred :: prepare
      procedure(advance_interface), deferred :: advance
      procedure :: start => scene_start
      procedure :: stop_requested => scene_stop_requested
      procedure :: memory_pack => scene_memory_pack
      procedure :: memory_unpack => scene_memory_unpack
      procedure :: finish => scene_finish
   end type scene_t

   abstract interface
      !> read and set up the scene's particles; nothing is written. ierr = 2: bad input
      subroutine prepare_interface(self, p, parts, ierr, msg)
         import :: scene_t, params_t, particles_t
         class(scene_t), intent(inout) :: self
         type(params_t), intent(in) :: p
         type(particles_t), intent(out) :: parts
         integer, intent(out) :: ierr
         character(len=*), intent(out) :: msg
      end subroutine prepare_interface
      !> advance every particle across one synchronisation interval of length dt_sync,
      !! flagging the accreted ones in parts%remove; ierr = run_failed with msg on failure.
      !! elapsed: the time advanced, dt_sync unless a stop request (a signal) made the
      !! scene synchronise its particles earlier
      subroutine advance_interface(self, parts, dt_sync, timer, elapsed, ierr, msg)
         import :: scene_t, particles_t, timing_t, dp
         class(scene_t), intent(inout) :: self
         type(particles_t), intent(inout) :: parts
         real(dp), intent(in) :: dt_sync
         type(timing_t), intent(inout) :: timer
         real(dp), intent(out) :: elapsed
         integer, intent(out) :: ierr
         character(len=*), intent(out) :: msg
      end subroutine advance_interface
   end interface

   public :: run_scene

contains

   !> a fresh (not restarted) run, before output 0: nothing by default
   subroutine scene_start(self, parts, dt_first, timer, ierr, msg)
      class(scene_t), intent(inout) :: self
      type(particles_t), intent(inout) :: parts
      real(dp), intent(in) :: dt_first
      type(timing_t), intent(inout) :: timer
      integer, intent(out) :: ierr
      character(len=*), intent(out) :: msg
      ierr = 0
      msg = ''
   end subroutine scene_start

   !> whether the scene has reached its goal early (checked at every synchronisation point;
   !! at_output: a snapshot of this time was just written, particles in ID order)
   logical function scene_stop_requested(self, parts, time, at_output)
      class(scene_t), intent(inout) :: self
      type(particles_t), intent(in) :: parts
      real(dp), intent(in) :: time
      logical, intent(in) :: at_output
      scene_stop_requested = .false.
   end function scene_stop_requested

   !> what the scene must carry across a restart beyond the particles, for the checkpoint
   !! (unallocated: nothing, the default)
   subroutine scene_memory_pack(self, packed)
      class(scene_t), intent(inout) :: self
      real(dp), allocatable, intent(out) :: packed(:)
   end subroutine scene_memory_pack

   !> a restart: what memory_pack stored (unallocated when the checkpoint holds nothing);
   !! ierr = 2 with msg when it cannot be used
   subroutine scene_memory_unpack(self, packed, ierr, msg)
      class(scene_t), intent(inout) :: self
      real(dp), allocatable, intent(in) :: packed(:)
      integer, intent(out) :: ierr
      character(len=*), intent(inout) :: msg
      ierr = 0
   end subroutine scene_memory_unpack

   !> after the last interval, with the particles in ID order: nothing by default
   subroutine scene_finish(self, parts, output_dir, ierr)
      class(scene_t), intent(inout) :: self
      type(particles_t), intent(inout) :: parts
      character(len=*), intent(in) :: output_dir
      integer, intent(out) :: ierr
      ierr = 0
   end subroutine scene_finish

   !> the run (after scene%prepare and the output directory checks).
   !! ierr: 0 ok, 2 invalid combination, run_failed (state written), 128 + signal, other: I/O
   subroutine run_scene(p, parts, scene, ierr, msg)
      type(params_t), intent(in) :: p
      type(particles_t), intent(inout) :: parts
      class(scene_t), intent(inout) :: scene
      integer, intent(out) :: ierr
      character(len=*), intent(out) :: msg
      type(accretion_record_t) :: record
      type(run_state_t) :: state
      type(timing_t) :: timer
      integer(i8), allocatable :: core_ids(:)
      character(len=:), allocatable :: dir, options_text
      real(dp) :: t_end, dt_output, dt_checkpoint, dt_row, t_next_output, t_next_checkpoint, t_next_row, t_sync, elapsed
      integer :: k_next, j_next, evo_unit, n_removed, status, signal_now, rows
      logical :: stop_now, at_output

      msg = ''
      dir = trim(p%run%output_dir)
      options_text = record_text(p)
      rows = p%run%rows_per_output
      dt_output = p%run%dt_output*scene%t_unit_code
      dt_row = dt_output/real(rows, dp)
      dt_checkpoint = p%run%dt_checkpoint*scene%t_unit_code
      t_end = scene%t_offset + p%run%t_end*scene%t_unit_code
      if (.not. (t_end > 0.0_dp)) then
         ierr = 2
         write (msg, '(a,es11.4,a)') 'run.t_end: ends before the start (the run starts ', &
            scene%t_offset/scene%t_unit_code, ' '//trim(p%run%t_unit)//' before its time origin)'
         return
      end if
      timer%wall_start = wall_now()
      ! a fresh run's levels are set for its first interval, from t = 0 to the first row (an
      ! output for tde: pericentre in the paper's runs) or t_end
      call begin_run(p, parts, scene, min(row_time(floor(-scene%t_offset/dt_row + index_slack) + 1), t_end), &
                     core_ids, record, state, timer, evo_unit, ierr, msg)
      if (ierr /= 0) return
      if (p%run%restart .and. .not. (t_end > state%time*(1.0_dp + end_slack))) then
         ierr = 2
         write (msg, '(a,es12.5,a,es12.5,a)') 'run.t_end: the run ends at t = ', t_end, &
            ' (code units), not after its newest checkpoint at t = ', state%time, '; give a later run.t_end'
         close (evo_unit)
         return
      end if
      k_next = floor((state%time - scene%t_offset)/dt_output + index_slack) + 1
      t_next_output = scene%t_offset + real(k_next, dp)*dt_output
      ! row j at t_offset + j dt_row; every rows-th row is an output (the same expression)
      j_next = floor((state%time - scene%t_offset)/dt_row + index_slack) + 1
      t_next_row = row_time(j_next)
      if (abs(t_end - (scene%t_offset + nint((t_end - scene%t_offset)/dt_output)*dt_output)) < 1.0e-9_dp*dt_output) &
         t_end = scene%t_offset + real(nint((t_end - scene%t_offset)/dt_output), dp)*dt_output
      t_next_checkpoint = state%time + dt_checkpoint

      do while (state%time < t_end*(1.0_dp - end_slack))
         t_sync = min(t_next_row, t_next_output, t_end)
         call scene%advance(parts, t_sync - state%time, timer, elapsed, ierr, msg)
         ! a stop request ended the interval early: checkpoint there (below), stop
         if (elapsed < t_sync - state%time) t_sync = state%time + elapsed
         call take_departed(scene, record, state%time)
         state%time = t_sync
         state%sync_index = state%sync_index + 1
         if (ierr /= 0) then
            scene%header%time = state%time
            call particles_sort_by_id(parts)
            call snapshot_write(dir//'/snap_failed.h5', scene%header, parts, status)
            write (msg, '(a,es12.5,a)') trim(msg)//' before t = ', state%time, '; state in snap_failed.h5'
            ierr = run_failed
            return
         end if
         call timer_start(timer, part_io)
         if (scene%has_bh) call accretion_collect(parts, record, state%time, n_removed)
         call evolution_row(evo_unit, state%time, parts, record%mass_total, core_ids, timer%steps)
         if (state%time >= t_next_row*(1.0_dp - time_slack)) then
            j_next = j_next + 1
            t_next_row = row_time(j_next)
         end if
         at_output = state%time >= t_next_output*(1.0_dp - time_slack) .or. state%time >= t_end*(1.0_dp - end_slack)
         if (at_output) then
            call write_output(state%next_output)
            if (ierr /= 0) return
            state%next_output = state%next_output + 1
            k_next = k_next + 1
            t_next_output = scene%t_offset + real(k_next, dp)*dt_output
         end if
         stop_now = scene%stop_requested(parts, state%time, at_output)
         signal_now = signal_received()
         if (state%time >= t_next_checkpoint*(1.0_dp - time_slack) .or. state%time >= t_end*(1.0_dp - end_slack) &
             .or. stop_now .or. signal_now /= 0) then
            state%steps = timer%steps
            state%particle_updates = timer%particle_updates
            scene%header%time = state%time
            call particles_sort_by_id(parts)
            call scene%memory_pack(state%scene_memory)
            call checkpoint_write(dir, scene%header, parts, record, state, options_text, p%run%keep_checkpoints, &
                                  ierr, msg)
            if (ierr /= 0) return
            t_next_checkpoint = state%time + dt_checkpoint
         end if
         if (scene%has_bh) call write_accreted(dir, record, ierr, msg)
         if (ierr /= 0) return
         call timer_stop(timer, part_io)
         call progress_line(timer, state%time/t_end, (state%time - scene%t_offset)/scene%t_unit_code, p%run%t_unit, &
                            trim(p%run%scene), .false.)
         if (stop_now) exit
         if (signal_now /= 0) then
            call timing_stop_on_signal(timer, dir, signal_now, state%time, '', ierr, msg)
            return
         end if
      end do
      call end_run(p, parts, scene, record, timer, state%time/t_end, &
                   (state%time - scene%t_offset)/scene%t_unit_code, evo_unit, ierr, msg)

   contains

      !> time of row j: an output time exactly where j is a multiple of rows
      real(dp) function row_time(j) result(time)
         integer, intent(in) :: j
         if (mod(j, rows) == 0) then
            time = scene%t_offset + real(j/rows, dp)*dt_output
         else
            time = scene%t_offset + real(j, dp)*dt_row
         end if
      end function row_time

      subroutine write_output(index)
         integer, intent(in) :: index
         scene%header%time = state%time
         scene%header%time_since_pericentre = state%time - scene%t_offset
         call particles_sort_by_id(parts)
         call snapshot_write(snapshot_name(dir, index), scene%header, parts, ierr)
         if (ierr /= 0) msg = 'cannot write '//snapshot_name(dir, index)//' (disk full or a file-size limit?)'
      end subroutine write_output

   end subroutine run_scene

   !> the end of a run: the last progress line, accreted.h5, the scene's final file
   !! (particles in ID order), timing.json and the summary line
   subroutine end_run(p, parts, scene, record, timer, fraction_done, t_shown, evo_unit, ierr, msg)
      type(params_t), intent(in) :: p
      type(particles_t), intent(inout) :: parts
      class(scene_t), intent(inout) :: scene
      type(accretion_record_t), intent(in) :: record
      type(timing_t), intent(inout) :: timer
      real(dp), intent(in) :: fraction_done, t_shown
      integer, intent(in) :: evo_unit
      integer, intent(out) :: ierr
      character(len=*), intent(inout) :: msg
      character(len=:), allocatable :: dir
      dir = trim(p%run%output_dir)
      ierr = 0
      timer%seconds(part_total) = wall_now() - timer%wall_start
      call progress_line(timer, min(fraction_done, 1.0_dp), t_shown, p%run%t_unit, trim(p%run%scene), .true.)
      if (scene%has_bh) call write_accreted(dir, record, ierr, msg)
      if (ierr /= 0) return
      call particles_sort_by_id(parts)
      call scene%finish(parts, dir, ierr)
      if (ierr /= 0) then
         msg = 'cannot write the scene''s final file in '//dir//' (disk full?)'
         return
      end if
      call timing_write_json(dir//'/timing.json', timer, ierr)
      if (ierr /= 0) then
         msg = 'cannot write '//dir//'/timing.json (disk full?)'
         return
      end if
      close (evo_unit)
      write (*, '("tdek: done: ",i0," particles present, ",i0," accreted (",i0," captured on plunging orbits); ",&
                 &i0," steps retried on finer levels (",i0," light-cone failures, ",i0," unconverged kicks); outputs in ",a)') &
         parts%n, record%n, timer%captures, timer%kick_retries, timer%light_cone_failures, timer%kick_failures, dir
   end subroutine end_run

   !> the particles the scene removed during the interval (scene%departed, times from the
   !! interval's start t_start) into the accretion record
   subroutine take_departed(scene, record, t_start)
      class(scene_t), intent(inout) :: scene
      type(accretion_record_t), intent(inout) :: record
      real(dp), intent(in) :: t_start
      integer :: k
      do k = 1, scene%departed%n
         call accretion_append(record, scene%departed%ids(k), scene%departed%masses(k), &
                               t_start + scene%departed%times(k))
      end do
      scene%departed%n = 0
      scene%departed%mass_total = 0.0_dp
   end subroutine take_departed

   subroutine write_accreted(dir, record, ierr, msg)
      character(len=*), intent(in) :: dir
      type(accretion_record_t), intent(in) :: record
      integer, intent(out) :: ierr
      character(len=*), intent(inout) :: msg
      call accreted_write(dir//'/accreted.h5', record%ids, record%masses, record%times, record%n, ierr)
      if (ierr /= 0) msg = 'cannot write '//dir//'/accreted.h5 (disk full or a file-size limit?)'
   end subroutine write_accreted

   !> the start of a run: the state of the newest checkpoint (restart), or the accretion
   !! at t = 0, the scene's start and output 0 (fresh); evolution.csv opened for its rows
   subroutine begin_run(p, parts, scene, dt_first, core_ids, record, state, timer, evo_unit, ierr, msg)
      type(params_t), intent(in) :: p
      type(particles_t), intent(inout) :: parts
      class(scene_t), intent(inout) :: scene
      real(dp), intent(in) :: dt_first
      integer(i8), allocatable, intent(out) :: core_ids(:)
      type(accretion_record_t), intent(inout) :: record
      type(run_state_t), intent(inout) :: state
      type(timing_t), intent(inout) :: timer
      integer, intent(out) :: evo_unit, ierr
      character(len=*), intent(out) :: msg
      character(len=:), allocatable :: dir, evolution_path, recorded, changed
      integer :: k, n_removed
      msg = ''
      dir = trim(p%run%output_dir)
      evolution_path = dir//'/evolution.csv'
      call core_ids_choose(parts, p%evolution%n_core, core_ids)
      if (p%run%restart) then
         call checkpoint_read(dir, p%run%restart_from, parts, record, state, recorded, ierr, msg)
         if (ierr /= 0) return
         changed = params_compare(p, split_lines(recorded))
         if (len(changed) > 0) then
            ierr = 2
            msg = 'run.restart: the namelist changes what the checkpoint was run with: '//changed// &
                  '; restart with the same physics (only '//params_restartable_keys()//' may change) or start '// &
                  'a new run'
            return
         end if
         call scene%memory_unpack(state%scene_memory, ierr, msg)
         if (ierr /= 0) return
         call evolution_truncate(evolution_path, state%time, ierr)
         call evolution_open(evolution_path, evo_unit, .true., ierr)
         if (ierr /= 0) then
            msg = 'cannot append to '//evolution_path//' (missing? a restart needs the evolution log '// &
                  'of the run it continues)'
            return
         end if
         timer%steps = state%steps
         timer%particle_updates = state%particle_updates
         write (*, '("tdek: restarting from t = ",es12.5," (output ",i0,")")') state%time, state%next_output
         ! SPH checkpoints of engines before 0.6.3 do not say which interval their levels halve
         if (allocated(parts%vhalf) .and. .not. (parts%level_interval > 0.0_dp)) &
            write (*, '(a)') 'tdek: warning: the checkpoint (engine before 0.6.3) does not record the interval '// &
               'its timestep levels halve; they are kept as they are for the first interval. A run resumed '// &
               'from a stop shortly before pericentre should be re-run from the start '// &
               '(docs/decisions/levels-across-intervals.md)'
      else
         if (scene%has_bh) then
            do k = 1, parts%n
               parts%remove(k) = inside_accretion_radius(scene%st, scene%r_acc, parts%pos(:, k))
            end do
            call accretion_collect(parts, record, 0.0_dp, n_removed)
         end if
         call scene%start(parts, dt_first, timer, ierr, msg)
         if (ierr /= 0) return
         call evolution_open(evolution_path, evo_unit, .false., ierr)
         if (ierr /= 0) then
            msg = 'cannot write '//evolution_path
            return
         end if
         call evolution_row(evo_unit, 0.0_dp, parts, record%mass_total, core_ids, 0_i8)
         scene%header%time = 0.0_dp
         scene%header%time_since_pericentre = -scene%t_offset
         call particles_sort_by_id(parts)
         call snapshot_write(snapshot_name(dir, 0), scene%header, parts, ierr)
         if (ierr /= 0) then
            msg = 'cannot write '//snapshot_name(dir, 0)
            return
         end if
         state%next_output = 1
      end if
      call write_run_parameters(p, dir//'/run_parameters.txt', ierr)
      if (ierr /= 0) msg = 'cannot write '//dir//'/run_parameters.txt (disk full?)'
   end subroutine begin_run

   !> the resolved parameters of the run, as tdek --check prints them, written atomically
   !! (after a restart's checks: a refused restart leaves the earlier file)
   subroutine write_run_parameters(p, path, ierr)
      type(params_t), intent(in) :: p
      character(len=*), intent(in) :: path
      integer, intent(out) :: ierr
      integer :: unit, status
      open (newunit=unit, file=path//'.tmp', status='replace', action='write', iostat=ierr)
      if (ierr /= 0) return
      write (unit, '(a)', iostat=ierr) '! resolved parameters of this run (tdek --check prints the same); tdek '// &
         code_version//' ('//code_source//')'
      if (ierr == 0) call params_write(unit, p)
      close (unit, iostat=status)
      if (ierr == 0) ierr = status
      if (ierr == 0) call rename_file(path//'.tmp', path, ierr)
   end subroutine write_run_parameters

   !> the options record of p as one text (lines separated by newlines)
   function record_text(p) result(text)
      type(params_t), intent(in) :: p
      character(len=:), allocatable :: text
      character(len=record_len), allocatable :: lines(:)
      integer :: k
      call params_record(p, lines)
      text = ''
      do k = 1, size(lines)
         text = text//trim(lines(k))//achar(10)
      end do
   end function record_text

   !> the lines of a newline-separated text
   function split_lines(text) result(lines)
      character(len=*), intent(in) :: text
      character(len=record_len), allocatable :: lines(:)
      integer :: start, stop_at
      allocate (lines(0))
      start = 1
      do while (start <= len(text))
         stop_at = index(text(start:), achar(10)) + start - 1
         if (stop_at < start) stop_at = len(text) + 1
         lines = [character(len=record_len) :: lines, text(start:stop_at - 1)]
         start = stop_at + 1
      end do
   end function split_lines

end module run_loop
